//! What the checker can find wrong, and how each is shown.

use crate::diag::Diag;
use crate::source::Span;
use crate::suggest::suggest;

/// A semantic error in a program (or in a name given on the command line).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CheckError {
    /// The file has no `circuit` block.
    #[error("no circuit is defined in this file")]
    NoCircuit {
        /// The start of the file.
        span: Span,
    },
    /// An `inst` names a circuit that is neither in the file nor in the stdlib.
    #[error("unknown circuit `{name}`")]
    UnknownCircuit {
        /// The name.
        name: String,
        /// Where it is used.
        span: Span,
        /// Circuits that could be meant.
        known: Vec<String>,
    },
    /// `--circuit NAME` names no circuit of the file.
    #[error("no circuit `{name}` in {file}")]
    NoSuchCircuit {
        /// The name given.
        name: String,
        /// The file.
        file: String,
        /// Circuits the file defines.
        known: Vec<String>,
    },
    /// Two circuits of one file share a name.
    #[error("circuit `{name}` is defined twice")]
    DuplicateCircuit {
        /// The name.
        name: String,
        /// First definition.
        first: Span,
        /// Second definition.
        second: Span,
    },
    /// Two declarations of one circuit share a name.
    #[error("`{name}` is declared twice")]
    DuplicateName {
        /// The name.
        name: String,
        /// First declaration.
        first: Span,
        /// Second declaration.
        second: Span,
    },
    /// A name that nothing declares.
    #[error("unknown name `{name}`")]
    UnknownName {
        /// The name.
        name: String,
        /// Where it is used.
        span: Span,
        /// A close declared name, if any.
        suggestion: Option<String>,
    },
    /// `a.b` where `a` is a neuron or a param.
    #[error("`{name}` is not an instance, so `{name}.{member}` means nothing")]
    NotAnInstance {
        /// The neuron or param.
        name: String,
        /// The member asked for.
        member: String,
        /// Where.
        span: Span,
    },
    /// An instance name used as a value.
    #[error("`{name}` is an instance, not a value")]
    InstanceNotValue {
        /// The instance.
        name: String,
        /// Where.
        span: Span,
        /// Its neurons.
        members: Vec<String>,
    },
    /// `inst.member` where the instance has no such member.
    #[error("instance `{inst}` (circuit `{circuit}`) has no member `{member}`")]
    UnknownMember {
        /// The instance.
        inst: String,
        /// Its circuit.
        circuit: String,
        /// The member asked for.
        member: String,
        /// Where.
        span: Span,
        /// Its members.
        members: Vec<String>,
    },
    /// `x := ...` where nothing declares `x`.
    #[error("equation for undeclared neuron `{name}`")]
    EquationForUndeclared {
        /// The name.
        name: String,
        /// The equation's target.
        span: Span,
        /// A close declared name, if any.
        suggestion: Option<String>,
    },
    /// `p := ...` where `p` is a param.
    #[error("`{name}` is a param, not a neuron; it cannot have an equation")]
    EquationForParam {
        /// The param.
        name: String,
        /// The equation's target.
        span: Span,
        /// Its declaration.
        decl: Span,
    },
    /// `u := ...` where `u` is this circuit's own input port.
    #[error("`{name}` is an input port; its value comes from outside the circuit")]
    EquationForInput {
        /// The input.
        name: String,
        /// The equation's target.
        span: Span,
        /// Its declaration.
        decl: Span,
    },
    /// `inst.y := ...` where `y` is not an input port of the instance.
    #[error("`{path}` is not an input of `{inst}`, so it cannot be driven from here")]
    EquationForInstanceNeuron {
        /// The dotted target.
        path: String,
        /// The instance.
        inst: String,
        /// The equation's target.
        span: Span,
        /// Inputs the instance has.
        inputs: Vec<String>,
    },
    /// Two equations for one neuron.
    #[error("neuron `{name}` has two equations")]
    DuplicateEquation {
        /// The neuron.
        name: String,
        /// First equation.
        first: Span,
        /// Second equation.
        second: Span,
    },
    /// A neuron in a constant expression (a delay, initial value, param or argument).
    #[error("the {what} must be a constant, but it reads neuron `{name}`")]
    NeuronInConstant {
        /// The neuron.
        name: String,
        /// What the constant is for.
        what: &'static str,
        /// Where.
        span: Span,
    },
    /// A param used in a constant before its declaration.
    #[error("param `{name}` is used before it is declared")]
    UsedBeforeDecl {
        /// The param.
        name: String,
        /// Where it is used.
        span: Span,
        /// Its declaration.
        decl: Span,
    },
    /// A delay that is negative or not finite.
    #[error("delay eps of `{name}` is {value}; it must be a finite number >= 0")]
    BadEps {
        /// The neuron.
        name: String,
        /// The value.
        value: f64,
        /// The eps expression.
        span: Span,
        /// The user's `inst` statement, when the delay is inside an instantiated circuit.
        site: Option<Span>,
    },
    /// A constant that is not finite.
    #[error("the {what} evaluates to {value}")]
    NotFinite {
        /// What the constant is for.
        what: &'static str,
        /// The value.
        value: f64,
        /// Where.
        span: Span,
        /// The user's `inst` statement, when the constant is inside an instantiated circuit.
        site: Option<Span>,
    },
    /// A cycle made only of dead neurons.
    #[error("algebraic loop among dead neurons: {}", show_path(cycle))]
    AlgebraicLoop {
        /// The neurons, in order, the first repeated at the end.
        cycle: Vec<String>,
        /// Their equations.
        spans: Vec<Span>,
    },
    /// A cable whose source depends on the neuron it modulates.
    #[error("two-way cable: `{cable}` modulates the input of `{target}`, but depends on `{target}` itself")]
    TwoWayCable {
        /// The neuron whose equation holds the product.
        target: String,
        /// The neuron used as coefficient.
        cable: String,
        /// The coefficient factor in the product.
        cable_span: Span,
        /// The place where the dependence back on `target` begins.
        back_span: Span,
        /// The path of dependence, `target -> ... -> cable`.
        path: Vec<String>,
    },
    /// A builtin called with the wrong number of arguments.
    #[error("`{func}` takes {expected} argument{}, but {found} {} given", if *expected == 1 { "" } else { "s" }, if *found == 1 { "was" } else { "were" })]
    WrongArity {
        /// The builtin.
        func: &'static str,
        /// Its arity.
        expected: usize,
        /// Arguments given.
        found: usize,
        /// The call.
        span: Span,
    },
    /// A call of something that is not a builtin.
    #[error("unknown function `{name}`")]
    UnknownFunction {
        /// The name.
        name: String,
        /// Where.
        span: Span,
    },
    /// An `inst` argument that the circuit has no param for.
    #[error("circuit `{circuit}` has no param `{name}`")]
    UnknownArg {
        /// The circuit.
        circuit: String,
        /// The argument.
        name: String,
        /// Where.
        span: Span,
        /// The params it has.
        params: Vec<String>,
    },
    /// An `inst` argument given twice.
    #[error("argument `{name}` is given twice")]
    DuplicateArg {
        /// The argument.
        name: String,
        /// First.
        first: Span,
        /// Second.
        second: Span,
    },
    /// A circuit that instantiates itself, directly or not.
    #[error("circuit `{}` instantiates itself: {}", chain[0], show_path(chain))]
    RecursiveInstance {
        /// The chain of circuits.
        chain: Vec<String>,
        /// The `inst` that closes the cycle.
        span: Span,
    },
    /// An instance input that nothing drives.
    #[error("input `{input}` of instance `{inst}` is not connected")]
    UnconnectedInput {
        /// The instance.
        inst: String,
        /// Its input.
        input: String,
        /// The `inst` statement.
        span: Span,
    },
    /// An attribute other than `@two_way`.
    #[error("unknown attribute `@{name}`")]
    UnknownAttr {
        /// The attribute.
        name: String,
        /// Where.
        span: Span,
    },
    /// An array size that is not a whole number of at least 1.
    #[error("the size of `{name}` must be a whole number of at least 1, but it is {value}")]
    BadSize {
        /// The array.
        name: String,
        /// The size's value.
        value: f64,
        /// The size expression.
        span: Span,
    },
    /// An array whose elements exceed what the checker unrolls.
    #[error("`{name}` would have {elements} elements; the limit is {limit}")]
    ArrayTooLarge {
        /// The array.
        name: String,
        /// Its element count.
        elements: u128,
        /// The limit.
        limit: u64,
        /// Its sizes.
        span: Span,
    },
    /// Unrolled arrays and sums make more expression nodes than the checker elaborates.
    #[error("the circuit's arrays and sums unroll to more than {limit} expression nodes")]
    UnrollTooLarge {
        /// The limit.
        limit: u64,
        /// The statement being unrolled when it was reached.
        span: Span,
    },
    /// `x[...]` where `x` is not an array.
    #[error("`{name}` is not an array, so it takes no index")]
    NotAnArray {
        /// The name.
        name: String,
        /// The indexed use.
        span: Span,
    },
    /// An array used without its index.
    #[error("`{name}` is an array of shape [{shape}]; use one element at a time")]
    ArrayNotIndexed {
        /// The array.
        name: String,
        /// Its shape, as written in a declaration.
        shape: String,
        /// The use.
        span: Span,
    },
    /// An element named with too few or too many indices.
    #[error("`{name}` has {expected} dimension(s), but {found} index(es) are given")]
    WrongIndexCount {
        /// The array.
        name: String,
        /// Its number of dimensions.
        expected: usize,
        /// The number of indices written.
        found: usize,
        /// The use.
        span: Span,
    },
    /// An index that is not a whole number.
    #[error("an index must be a whole number, but this one is {value}")]
    BadIndex {
        /// Its value.
        value: f64,
        /// The index expression.
        span: Span,
    },
    /// An index outside its dimension.
    #[error("index {value} is out of range for dimension {dim} of `{name}`, which runs 0 to {last}")]
    IndexOutOfRange {
        /// The array.
        name: String,
        /// The dimension (counted from 1).
        dim: usize,
        /// The index's value.
        value: i64,
        /// The dimension's last index.
        last: usize,
        /// The index expression.
        span: Span,
        /// The user's instantiation, when the error is in another file.
        site: Option<Span>,
    },
    /// `sum(j, body)` whose range cannot be told from the body.
    #[error("cannot tell how far `{index}` runs in this sum")]
    SumRangeUnknown {
        /// The index variable.
        index: String,
        /// The sum.
        span: Span,
    },
    /// `sum(j, body)` where `j` indexes dimensions of different sizes.
    #[error("`{index}` indexes dimensions of different sizes in this sum: {sizes}")]
    SumRangeMismatch {
        /// The index variable.
        index: String,
        /// The sizes found, as text.
        sizes: String,
        /// The sum.
        span: Span,
        /// One use with each size.
        uses: Vec<Span>,
    },
    /// A malformed `sum(...)`.
    #[error("`sum` takes an index variable and a body: `sum(j, w[j] * x[j])` or `sum(j, N, ...)`")]
    BadSum {
        /// The call.
        span: Span,
    },
    /// Two index variables of one equation with the same name.
    #[error("the index variable `{name}` is used twice in this target")]
    DuplicateIndexVar {
        /// The name.
        name: String,
        /// The target.
        span: Span,
    },
    /// `--set P=V` for a param that array sizes or indices read.
    #[error("`{name}` shapes the circuit's arrays, so it cannot be set at run time")]
    FixedParam {
        /// The param.
        name: String,
        /// Its declaration.
        span: Span,
    },
    /// A circuit that, with its instances expanded, is beyond what the checker elaborates.
    #[error("circuit `{circuit}` is too large to elaborate: {reason}")]
    TooLarge {
        /// The circuit.
        circuit: String,
        /// Which limit it exceeds, and by how much.
        reason: String,
        /// Its name in its definition.
        span: Span,
    },
    /// `--set NAME=VALUE` with a name that is neither a param nor a neuron.
    #[error("--set {name}: the circuit has no param or neuron `{name}`")]
    UnknownSetName {
        /// The name.
        name: String,
        /// Params of the circuit.
        params: Vec<String>,
        /// A close name, if any.
        suggestion: Option<String>,
    },
}

/// The most steps of a loop or path spelled out, and marked in the source.
const MAX_STEPS: usize = 12;

/// `a -> b -> c`, with the middle left out of a long path: `a -> b -> ... (9,990 more) -> z`.
fn show_path(names: &[String]) -> String {
    if names.len() <= MAX_STEPS {
        return names.join(" -> ");
    }
    let head = &names[..MAX_STEPS - 2];
    let tail = &names[names.len() - 2..];
    format!("{} -> ... ({} more) -> {}", head.join(" -> "), names.len() - MAX_STEPS, tail.join(" -> "))
}

fn one_of(names: &[String]) -> String {
    if names.is_empty() {
        return "none".into();
    }
    let shown: Vec<String> = names.iter().take(12).map(|n| format!("`{n}`")).collect();
    let more = if names.len() > 12 { format!(" and {} more", names.len() - 12) } else { String::new() };
    format!("{}{more}", shown.join(", "))
}

/// Puts the user's instantiation first, so the diagnostic opens on the line they wrote.
fn with_site(d: Diag, site: Option<Span>) -> Diag {
    match site {
        Some(s) => d.label(s, "instantiated here; its arguments give this value"),
        None => d,
    }
}

fn did_you_mean(s: &Option<String>, otherwise: &str) -> String {
    match s {
        Some(s) => format!("did you mean `{s}`?"),
        None => otherwise.to_string(),
    }
}

impl CheckError {
    /// The diagnostic for this error.
    pub fn to_diag(&self) -> Diag {
        let msg = self.to_string();
        use CheckError::*;
        match self {
            FixedParam { span, .. } => Diag::error("rnnc::fixed_param", msg)
                .label(*span, "declared here")
                .help("sizes and indices are fixed when the circuit is checked: change the value in the file, or in the `inst` arguments that set it"),
            BadSize { span, .. } => Diag::error("rnnc::bad_size", msg)
                .label(*span, "not a whole number >= 1")
                .help("sizes are constant expressions over numbers and params, e.g. `var h[H](1);` or `param w[IN, 4 * H] = 0;`"),
            ArrayTooLarge { span, .. } => Diag::error("rnnc::array_too_large", msg)
                .label(*span, "these sizes")
                .help("every element becomes a scalar param or neuron; split the array or use smaller sizes"),
            UnrollTooLarge { span, .. } => Diag::error("rnnc::unroll_too_large", msg)
                .label(*span, "unrolling this statement passed the limit")
                .help("use smaller arrays or fewer terms per sum"),
            NotAnArray { span, .. } => Diag::error("rnnc::not_an_array", msg)
                .label(*span, "indexed here")
                .help("declare it with sizes to make it an array, e.g. `var h[4](1);`, or drop the index"),
            ArrayNotIndexed { name, shape, span } => {
                let idx = if shape.contains(',') { "i, j" } else { "i" };
                Diag::error("rnnc::array_not_indexed", msg)
                    .label(*span, "an array")
                    .help(format!("index it, e.g. `{name}[{idx}]` in an equation `y[i] := ...;`, or sum over it: `sum(j, w[j] * {name}[j])`"))
            }
            WrongIndexCount { expected, span, .. } => Diag::error("rnnc::index_count", msg)
                .label(*span, "indexed here")
                .help(format!("give exactly {expected} index(es), separated by commas")),
            BadIndex { span, .. } => Diag::error("rnnc::bad_index", msg)
                .label(*span, "not a whole number")
                .help("indices are integer expressions over numbers, params and index variables"),
            IndexOutOfRange { span, site, .. } => with_site(
                Diag::error("rnnc::index_out_of_range", msg).label(*span, "out of range"),
                *site,
            )
            .help("indices count from 0; check the offsets (e.g. `H + i` for the second gate block)"),
            SumRangeUnknown { index, span } => Diag::error("rnnc::sum_range", msg)
                .label(*span, "this sum")
                .help(format!("use `{index}` alone as an index of an array in the body (`w[{index}, i] * x[{index}]`), or give the count: `sum({index}, N, ...)`")),
            SumRangeMismatch { index, span, uses, .. } => {
                let mut d = Diag::error("rnnc::sum_range", msg).label(*span, "this sum");
                for u in uses {
                    d = d.label(*u, "indexed here");
                }
                d.help(format!("every array that `{index}` indexes alone must have the same size there; give the count to choose: `sum({index}, N, ...)`"))
            }
            BadSum { span } => Diag::error("rnnc::bad_sum", msg)
                .label(*span, "this sum")
                .help("the first argument is a new name for the index, e.g. `sum(j, kernel[j, i] * x[j])`"),
            DuplicateIndexVar { span, .. } => Diag::error("rnnc::duplicate_index", msg)
                .label(*span, "this target")
                .help("give each dimension its own index variable, e.g. `w[i, j] := ...;`"),
            NoCircuit { span } => Diag::error("rnnc::no_circuit", msg)
                .label(*span, "expected `circuit NAME { ... }`")
                .help("define a circuit, e.g. `circuit sin { var y1(0.1) = 0.0; y1 := 1.0 * y1; }`"),
            UnknownCircuit { name, span, known } => Diag::error("rnnc::unknown_circuit", msg)
                .label(*span, "not defined in this file or the stdlib")
                .help(match suggest(name, known.iter().map(String::as_str)) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => format!("known circuits: {}", one_of(known)),
                }),
            NoSuchCircuit { name, known, .. } => Diag::error("rnnc::no_such_circuit", msg).help(
                match suggest(name, known.iter().map(String::as_str)) {
                    Some(s) => format!("did you mean `{s}`? The file defines {}", one_of(known)),
                    None => format!("the file defines {}", one_of(known)),
                },
            ),
            DuplicateCircuit { first, second, .. } => Diag::error("rnnc::duplicate_circuit", msg)
                .label(*second, "defined again here")
                .label(*first, "first defined here")
                .help("rename one of them"),
            DuplicateName { first, second, .. } => Diag::error("rnnc::duplicate_name", msg)
                .label(*second, "declared again here")
                .label(*first, "first declared here")
                .help("every neuron, param and instance of a circuit needs its own name"),
            UnknownName { span, suggestion, name } => Diag::error("rnnc::unknown_name", msg)
                .label(*span, "not declared in this circuit")
                .help(did_you_mean(
                    suggestion,
                    &format!("declare it first, e.g. `var {name}(0.1) = 0.0;` or `param {name} = 1.0;`"),
                )),
            NotAnInstance { span, .. } => Diag::error("rnnc::not_an_instance", msg)
                .label(*span, "has no members")
                .help("only instances (`inst NAME = CIRCUIT(...);`) have dotted members"),
            InstanceNotValue { name, span, members } => Diag::error("rnnc::instance_not_value", msg)
                .label(*span, "an instance")
                .help(format!("use one of its neurons, e.g. `{name}.{}`", members.first().map_or("y", |s| s))),
            UnknownMember { member, span, members, .. } => Diag::error("rnnc::unknown_member", msg)
                .label(*span, "no such member")
                .help(match suggest(member, members.iter().map(String::as_str)) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => format!("its members are {}", one_of(members)),
                }),
            EquationForUndeclared { span, suggestion, name } => Diag::error("rnnc::undeclared_equation", msg)
                .label(*span, "not declared")
                .help(did_you_mean(suggestion, &format!("declare it: `var {name}(0.1) = 0.0;`"))),
            EquationForParam { span, decl, .. } => Diag::error("rnnc::param_equation", msg)
                .label(*span, "equation for a param")
                .label(*decl, "declared as a param here")
                .help("declare it with `var NAME(EPS) = INIT;` if it should change over time"),
            EquationForInput { span, decl, .. } => Diag::error("rnnc::input_equation", msg)
                .label(*span, "equation for an input")
                .label(*decl, "declared as an input here")
                .help("a circuit that uses this one drives it with `INSTANCE.NAME := ...;`; inside, declare a `var` instead"),
            EquationForInstanceNeuron { span, inputs, .. } => Diag::error("rnnc::instance_equation", msg)
                .label(*span, "not an input port")
                .help(format!("only input ports of an instance can be driven; its inputs are {}", one_of(inputs))),
            DuplicateEquation { first, second, .. } => Diag::error("rnnc::duplicate_equation", msg)
                .label(*second, "second equation")
                .label(*first, "first equation")
                .help("a neuron has one equation; add the terms together in one right-hand side"),
            NeuronInConstant { span, .. } => Diag::error("rnnc::neuron_in_constant", msg)
                .label(*span, "a neuron")
                .help("delays, initial values, params and instance arguments are fixed before the run; use numbers and params"),
            UsedBeforeDecl { span, decl, .. } => Diag::error("rnnc::used_before_decl", msg)
                .label(*span, "used here")
                .label(*decl, "declared later here")
                .help("move the param's declaration above this line"),
            BadEps { span, site, .. } => with_site(Diag::error("rnnc::bad_eps", msg), *site)
                .label(*span, "this delay")
                .help(format!(
                    "use eps > 0 for a delayed neuron, or eps = 0 for a dead (instantaneous) one{}",
                    if site.is_some() { "; check the instance's arguments" } else { "" }
                )),
            NotFinite { span, site, .. } => with_site(Diag::error("rnnc::not_finite", msg), *site)
                .label(*span, "this value")
                .help(format!(
                    "constants must evaluate to finite numbers{}",
                    if site.is_some() { "; check the instance's arguments" } else { "" }
                )),
            AlgebraicLoop { cycle, spans } => {
                let mut d = Diag::error("rnnc::algebraic_loop", msg);
                // Mark the first steps only: a loop through 10,000 neurons is one mistake.
                for (i, s) in spans.iter().enumerate().take(MAX_STEPS) {
                    d = d.label(*s, format!("`{}` is computed from `{}`", cycle[i], cycle[i + 1]));
                }
                d.help("dead neurons (eps = 0) are computed instantly, so they cannot depend on themselves; give one neuron of the loop a delay eps > 0")
            }
            TwoWayCable { cable_span, back_span, path, target, cable } => Diag::error("rnnc::two_way_cable", msg)
                .label(*cable_span, format!("`{cable}` is used as a coefficient in `{target}`'s equation"))
                .label(*back_span, format!("here `{target}` flows back: {}", show_path(path)))
                .help("cables carry information one way, from an upper layer down (seed 003 §2.1): break the path; or, if the feedback is intended (a gated cell, a Van der Pol oscillator), allow it for the whole circuit with the attribute `@two_way` written before it: `@two_way circuit NAME { ... }`"),
            WrongArity { span, func, expected, .. } => Diag::error("rnnc::arity", msg)
                .label(*span, "this call")
                .help(format!("call it as {}", match *expected {
                    1 => format!("`{func}(x)`"),
                    2 => format!("`{func}(a, b)`"),
                    _ => format!("`{func}(x, lo, hi)`"),
                })),
            UnknownFunction { name, span } => {
                let names: Vec<&str> = crate::ir::Func::ALL.iter().map(|f| f.name()).collect();
                Diag::error("rnnc::unknown_function", msg).label(*span, "not a builtin").help(
                    match suggest(name, names.iter().copied()) {
                        Some(s) => format!("did you mean `{s}`? The builtins are {}", names.join(", ")),
                        None => format!("the builtins are {}", names.join(", ")),
                    },
                )
            }
            UnknownArg { name, span, params, .. } => Diag::error("rnnc::unknown_arg", msg)
                .label(*span, "no such param")
                .help(match suggest(name, params.iter().map(String::as_str)) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => format!("its params are {}", one_of(params)),
                }),
            DuplicateArg { first, second, .. } => Diag::error("rnnc::duplicate_arg", msg)
                .label(*second, "given again here")
                .label(*first, "first given here")
                .help("give each param once"),
            RecursiveInstance { span, .. } => Diag::error("rnnc::recursive_instance", msg)
                .label(*span, "this instance closes the cycle")
                .help("a circuit cannot contain itself; the circuit would be infinitely large"),
            UnconnectedInput { span, inst, input } => Diag::error("rnnc::unconnected_input", msg)
                .label(*span, "instantiated here")
                .help(format!("drive it with an equation, e.g. `{inst}.{input} := 0.0;`")),
            UnknownAttr { span, .. } => Diag::error("rnnc::unknown_attr", msg)
                .label(*span, "not an attribute")
                .help("the only attribute is `@two_way`, which allows cables that feed back"),
            TooLarge { span, .. } => Diag::error("rnnc::too_large", msg)
                .label(*span, "this circuit")
                .help("every `inst` is a full copy of its circuit, and circuits that each instantiate the one below several times grow exponentially; use fewer levels of instances or fewer copies"),
            UnknownSetName { params, suggestion, .. } => Diag::error("rnnc::unknown_set", msg).help(match suggestion {
                Some(s) => format!("did you mean `{s}`?"),
                None => format!("its params are {}; a neuron's name sets its initial value", one_of(params)),
            }),
        }
    }
}
