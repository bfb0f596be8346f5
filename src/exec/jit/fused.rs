//! The straight-line shape's fused steps: one native function advancing the whole state by one
//! Euler or RK4 step, every stage inlined, constants folded, state kept in registers.
//!
//! The function is `fn(y: *mut f64, values: *mut f64, params: *const f64, aux: *const f64,
//! steps: u64) -> u64`, and takes `steps` (at least 1) steps of one size in a loop, stopping after
//! the first that leaves a state non-finite; it returns how many it took. A whole run of a
//! circuit without inputs is then one call, not one call per step, and a small circuit's RK4
//! state stays in registers from one step to the next.
//! `y` is the state vector (read, then overwritten with each step's result), `values` the neuron
//! slots (the dead neurons without an equation are read there: they hold their initial value;
//! circuits of [`MEMORY_MIN`] states or more keep their stage states in the state slots and
//! [`scratch_len`] slots after the plan's), `params` the bound params and `aux` the step's
//! numbers laid out as [`Aux`] says (including the folded constants). Each
//! stage computes the dead neurons of [`Circuit::dead_order`] in order, then every drive (and,
//! for Euler, every right-hand side: a unit delay takes it), with exactly the operations of
//! [`super::plan`] (so of the interpreter), then combines them exactly as `solve::rk4` and
//! `solve::euler` do, two neurons per SIMD operation (IEEE arithmetic lane by lane is the scalar
//! arithmetic, so the bits are the same). A pair of relaxing neurons forms its drives `r - y`
//! with one vector subtraction; a pair with a folded drive evaluates each lane's drive.

use super::JitError;
use super::emit::{Helpers, builtin, offset};
use crate::ir::{Circuit, Drive, Expr, ExprId, NeuronId, Role};
use crate::solve::Method;
use cranelift_codegen::Context;
use cranelift_codegen::ir::condcodes::FloatCC;
use cranelift_codegen::ir::{AbiParam, BlockArg, FuncRef, InstBuilder, MemFlagsData, Type, UserFuncName, Value, types};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::JITModule;
use cranelift_module::{FuncId, Module};
use std::collections::HashMap;

/// A compiled fused step, run `steps` times (see the module's doc). Calling it is sound when `y`
/// holds the state vector, `values`, `params` and `aux` point to buffers of the lengths the plan
/// and [`Aux`] give, `steps >= 1`, and no other reference to `y` is in use.
pub(crate) type FusedFn =
    unsafe extern "C" fn(y: *mut f64, values: *mut f64, params: *const f64, aux: *const f64, steps: u64) -> u64;

/// Where the numbers of a step are in the `aux` buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Aux {
    /// Number of state neurons.
    pub states: usize,
    /// Number of input ports.
    pub inputs: usize,
    /// Number of constants.
    pub consts: usize,
}

impl Aux {
    /// Input `j`'s value at stage time `k` (0: `t`, 1: `t + h/2`, 2: `t + h`).
    pub fn input(self, k: usize, j: usize) -> usize {
        k * self.inputs + j
    }

    /// State `i`'s RK4 step constant `c` (0: `c1`, 1: `c3`, 2: `c4` of `solve::StepCoefs`).
    pub fn rk4(self, c: usize, i: usize) -> usize {
        3 * self.inputs + c * self.states + i
    }

    /// State `i`'s `alpha = h / eps` (Euler).
    pub fn alpha(self, i: usize) -> usize {
        3 * self.inputs + 3 * self.states + i
    }

    /// Constant `k` of the code.
    pub fn constant(self, k: usize) -> usize {
        3 * self.inputs + 4 * self.states + k
    }

    /// Length of the buffer.
    pub fn len(self) -> usize {
        3 * self.inputs + 4 * self.states + self.consts
    }
}

/// What a fused step is made of.
pub(crate) struct Fused<'a> {
    pub circuit: &'a Circuit,
    pub folded: &'a [Option<f64>],
    pub layout: &'a [u32],
    pub aux: Aux,
    /// The folded constants the code reads (from `aux`: a load folded into the instruction
    /// using it is much shorter code than an immediate, which matters once the code is large).
    pub consts: Vec<f64>,
    const_index: HashMap<u64, usize>,
}

impl<'a> Fused<'a> {
    /// The fused steps of `circuit`; `aux.consts` is filled in.
    pub(crate) fn new(circuit: &'a Circuit, folded: &'a [Option<f64>], layout: &'a [u32], mut aux: Aux) -> Self {
        let mut consts = Vec::new();
        let mut const_index = HashMap::new();
        let exprs = &circuit.exprs;
        for id in 0..exprs.len() as ExprId {
            if folded[id as usize].is_some() {
                continue;
            }
            for op in exprs.operands(id) {
                if let Some(c) = folded[op as usize] {
                    const_index.entry(c.to_bits()).or_insert_with(|| {
                        consts.push(c);
                        consts.len() - 1
                    });
                }
            }
        }
        aux.consts = consts.len();
        Fused { circuit, folded, layout, aux, consts, const_index }
    }
}

/// How a neuron is read inside a stage.
#[derive(Clone, Copy)]
enum Source {
    /// State neuron `i`: the stage's state.
    State(usize),
    /// Input `j`: from `aux`.
    Input(usize),
    /// A dead neuron with an equation: computed in the stage.
    Dead,
    /// Anything else holds its value in `values`.
    Held,
}

/// A state-sized buffer in memory: slot i is `ptrs[ptr][base + i]`.
#[derive(Clone, Copy)]
struct Buf {
    ptr: usize,
    base: usize,
}

struct Emitter<'a, 'm> {
    f: &'a Fused<'a>,
    module: &'m mut JITModule,
    helpers: &'a Helpers,
    calls: Vec<(crate::ir::Func, FuncRef)>,
    sources: Vec<Source>,
    ptrs: [Value; 4],
    /// Where the stage's state is read from, when it is in memory rather than in registers.
    state_buf: Option<Buf>,
    /// Values of neuron-free nodes, params and held neurons: the same in every stage.
    invariant: HashMap<ExprId, Value>,
    held: HashMap<NeuronId, Value>,
    /// Values of nodes computed in the current stage, and of the stage's neurons.
    memo: HashMap<ExprId, Value>,
    neurons: HashMap<NeuronId, Value>,
    free: Vec<bool>,
}

const Y: usize = 0;
const VALUES: usize = 1;
const PARAMS: usize = 2;
const AUXP: usize = 3;

impl Emitter<'_, '_> {
    fn mem() -> MemFlagsData {
        MemFlagsData::trusted()
    }

    fn flags(ty: Type) -> MemFlagsData {
        // Vectors are only 8-byte aligned.
        if ty == types::F64 { Self::mem() } else { MemFlagsData::new().with_notrap() }
    }

    fn load(&self, b: &mut FunctionBuilder, ty: Type, ptr: usize, k: usize) -> Value {
        b.ins().load(ty, Self::flags(ty), self.ptrs[ptr], offset(k as u32))
    }

    fn store(&self, b: &mut FunctionBuilder, v: Value, ptr: usize, k: usize) {
        let ty = b.func.dfg.value_type(v);
        b.ins().store(Self::flags(ty), v, self.ptrs[ptr], offset(k as u32));
    }

    fn is_leaf(&self, id: ExprId) -> bool {
        self.f.folded[id as usize].is_some() || matches!(self.f.circuit.exprs.get(id), Expr::Neuron(_) | Expr::Param(_))
    }

    /// Whether the value of `id` is a load that can become an operand of its (only) user.
    fn is_load(&self, id: ExprId) -> bool {
        match self.f.circuit.exprs.get(id) {
            Expr::Neuron(n) => self.state_buf.is_some() && matches!(self.sources[n], Source::State(_)),
            _ => self.f.folded[id as usize].is_some(),
        }
    }

    fn known(&self, id: ExprId) -> bool {
        self.memo.contains_key(&id) || self.invariant.contains_key(&id)
    }

    /// The value of a leaf or of an already computed node, in stage `k` (stage time index).
    fn operand(&mut self, b: &mut FunctionBuilder, id: ExprId, k: usize) -> Value {
        if let Some(c) = self.f.folded[id as usize] {
            return match self.f.const_index.get(&c.to_bits()) {
                Some(&j) => {
                    b.ins().load(types::F64, Self::mem(), self.ptrs[AUXP], offset(self.f.aux.constant(j) as u32))
                }
                None => b.ins().f64const(c),
            };
        }
        match self.f.circuit.exprs.get(id) {
            Expr::Neuron(n) => self.neuron(b, n, k),
            Expr::Param(p) => {
                if let Some(&v) = self.invariant.get(&id) {
                    return v;
                }
                let v = b.ins().load(types::F64, Self::mem().with_readonly(), self.ptrs[PARAMS], offset(p as u32));
                self.invariant.insert(id, v);
                v
            }
            _ => match self.memo.get(&id) {
                Some(&v) => v,
                None => self.invariant[&id],
            },
        }
    }

    fn neuron(&mut self, b: &mut FunctionBuilder, n: NeuronId, k: usize) -> Value {
        if let Some(&v) = self.neurons.get(&n) {
            return v;
        }
        let v = match self.sources[n] {
            // In memory: a fresh load per use, so that each can be folded into its user.
            Source::State(i) => {
                let buf = self.state_buf.expect("states in registers are set before use");
                return self.load(b, types::F64, buf.ptr, buf.base + i);
            }
            Source::Dead => unreachable!("dead neurons are computed before use"),
            Source::Input(j) => self.load(b, types::F64, AUXP, self.f.aux.input(k, j)),
            Source::Held => {
                if let Some(&v) = self.held.get(&n) {
                    return v;
                }
                let v = self.load(b, types::F64, VALUES, self.f.layout[n] as usize);
                self.held.insert(n, v);
                return v;
            }
        };
        self.neurons.insert(n, v);
        v
    }

    /// Computes expression `root` in the current stage.
    fn eval(&mut self, b: &mut FunctionBuilder, root: ExprId, k: usize) -> Value {
        let c: &Circuit = self.f.circuit;
        let exprs = &c.exprs;
        let mut nodes = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut stack = vec![root];
        while let Some(id) = stack.pop() {
            if self.is_leaf(id) || self.known(id) || !seen.insert(id) {
                continue;
            }
            nodes.push(id);
            stack.extend(exprs.operands(id));
        }
        nodes.sort_unstable();
        for id in nodes {
            let op = |b: &mut FunctionBuilder, e: &mut Self, a: ExprId| e.operand(b, a, k);
            // A unit weight is no multiplication: `1 * x == x / 1 == x` and `-1 * x == x / -1
            // == -x` exactly (NaN payloads aside, as everywhere), and a paper circuit's
            // couplings are mostly `1.0 * y`: at N = 2 the multiplications were a third of the
            // chain of dependent operations.
            let unit = |e: &Self, a: ExprId| match e.f.folded[a as usize] {
                Some(c) if c == 1.0 || c == -1.0 => Some(c),
                _ => None,
            };
            let scaled = match exprs.get(id) {
                Expr::Mul(x, y) => unit(self, x).map(|c| (c, y)).or_else(|| unit(self, y).map(|c| (c, x))),
                Expr::Div(x, y) => unit(self, y).map(|c| (c, x)),
                _ => None,
            };
            let v = match exprs.get(id) {
                _ if let Some((c, x)) = scaled => {
                    let x = op(b, self, x);
                    if c == 1.0 { x } else { b.ins().fneg(x) }
                }
                Expr::Neg(x) => {
                    let x = op(b, self, x);
                    b.ins().fneg(x)
                }
                Expr::Add(x, y) | Expr::Sub(x, y) | Expr::Mul(x, y) | Expr::Div(x, y) => {
                    let commutes = matches!(exprs.get(id), Expr::Add(..) | Expr::Mul(..));
                    // x86 folds a load into the second operand only; `+` and `*` commute
                    // exactly (NaN payloads aside), so put a load there.
                    let (x, y) = if commutes && self.is_load(x) && !self.is_load(y) { (y, x) } else { (x, y) };
                    let (x, y) = (op(b, self, x), op(b, self, y));
                    match exprs.get(id) {
                        Expr::Add(..) => b.ins().fadd(x, y),
                        Expr::Sub(..) => b.ins().fsub(x, y),
                        Expr::Mul(..) => b.ins().fmul(x, y),
                        _ => b.ins().fdiv(x, y),
                    }
                }
                Expr::Call(f, args) => {
                    let n = f.arity();
                    let mut a = [Value::from_u32(0); 3];
                    for (j, slot) in a.iter_mut().enumerate() {
                        *slot = op(b, self, args[if j < n { j } else { 0 }]);
                    }
                    builtin(b, self.module, self.helpers, &mut self.calls, f, a)
                }
                Expr::Const(_) | Expr::Param(_) | Expr::Neuron(_) => unreachable!("leaves are not pending"),
            };
            if self.free[id as usize] {
                self.invariant.insert(id, v);
            } else {
                self.memo.insert(id, v);
            }
        }
        self.operand(b, root, k)
    }

    /// Starts a stage: its state is `cur` (in registers) or `buf` (in memory), its inputs are
    /// those of stage time `k`; the dead neurons are computed.
    fn begin_stage(&mut self, b: &mut FunctionBuilder, cur: &[Value], buf: Option<Buf>, k: usize, states: &[NeuronId]) {
        self.memo.clear();
        self.neurons.clear();
        self.state_buf = buf;
        if buf.is_none() {
            for (i, &n) in states.iter().enumerate() {
                self.neurons.insert(n, cur[i]);
            }
        }
        let c = self.f.circuit;
        for &d in &c.dead_order {
            if let Some(r) = c.neurons[d].rhs {
                let v = self.eval(b, r, k);
                self.neurons.insert(d, v);
            }
        }
    }

    /// The right-hand sides of the states of group `g` in the current stage.
    fn rhs(&mut self, b: &mut FunctionBuilder, g: Group, k: usize, states: &[NeuronId]) -> Vec<Value> {
        let c = self.f.circuit;
        (g.i..g.i + g.len)
            .map(|i| match c.neurons[states[i]].rhs {
                Some(r) => self.eval(b, r, k),
                None => self.neuron(b, states[i], k),
            })
            .collect()
    }
}

impl Emitter<'_, '_> {
    /// The drives of the states of group `g` in the current stage, as one value; `cv` is the
    /// group's stage state and `r` its right-hand sides when the caller has them already.
    fn drive(
        &mut self,
        b: &mut FunctionBuilder,
        g: Group,
        k: usize,
        states: &[NeuronId],
        cv: Value,
        r: Option<&[Value]>,
    ) -> Value {
        let c = self.f.circuit;
        if (g.i..g.i + g.len).all(|i| c.drive(i) == Drive::Relax) {
            let owned;
            let r = match r {
                Some(r) => r,
                None => {
                    owned = self.rhs(b, g, k, states);
                    &owned
                }
            };
            let rv = g.pack(b, r);
            return b.ins().fsub(rv, cv);
        }
        let mut lanes = Vec::with_capacity(g.len);
        for (lane, i) in (g.i..g.i + g.len).enumerate() {
            let v = match c.drive(i) {
                Drive::Folded(d) => self.eval(b, d, k),
                Drive::Relax => {
                    let ri = match (r, c.neurons[states[i]].rhs) {
                        (Some(r), _) => r[lane],
                        (None, Some(root)) => self.eval(b, root, k),
                        (None, None) => self.neuron(b, states[i], k),
                    };
                    let x = self.neuron(b, states[i], k);
                    b.ins().fsub(ri, x)
                }
            };
            lanes.push(v);
        }
        g.pack(b, &lanes)
    }
}

/// Circuits with fewer state neurons keep the arithmetic of the step scalar.
pub(crate) const PAIR_MIN: usize = 4;

/// Circuits with at least this many state neurons keep the stage states in memory (registers
/// would spill anyway, and loads fold into the instructions using them).
pub(crate) const MEMORY_MIN: usize = 16;

/// Extra `values` slots the fused steps of `states` state neurons use after the plan's.
pub(crate) fn scratch_len(states: usize) -> usize {
    if states >= MEMORY_MIN { 3 * states } else { 0 }
}

/// Neurons `i..i + len` (1 or 2) of a state-sized vector, as one value.
#[derive(Clone, Copy)]
struct Group {
    i: usize,
    len: usize,
}

impl Group {
    fn ty(self) -> Type {
        if self.len == 2 { types::F64X2 } else { types::F64 }
    }

    fn pack(self, b: &mut FunctionBuilder, v: &[Value]) -> Value {
        if self.len == 1 {
            return v[0];
        }
        // A splat is one instruction; `scalar_to_vector` would also zero lane 1 first.
        let lo = b.ins().splat(types::F64X2, v[0]);
        b.ins().insertlane(lo, v[1], 1)
    }

    fn unpack(self, b: &mut FunctionBuilder, v: Value, out: &mut Vec<Value>) {
        if self.len == 1 {
            out.push(v);
        } else {
            for lane in 0..2 {
                out.push(b.ins().extractlane(v, lane));
            }
        }
    }

    fn splat(self, b: &mut FunctionBuilder, x: Value) -> Value {
        if self.len == 1 { x } else { b.ins().splat(types::F64X2, x) }
    }
}

impl Fused<'_> {
    /// Defines the fused step of `method` (Euler or RK4) in `module`; `scratch` is the first
    /// of the [`scratch_len`] extra slots of `values`.
    pub(crate) fn define(
        &self,
        module: &mut JITModule,
        ctx: &mut Context,
        fctx: &mut FunctionBuilderContext,
        helpers: &Helpers,
        method: Method,
        scratch: usize,
    ) -> Result<FuncId, JitError> {
        let c = self.circuit;
        let states = c.states();
        let mut sources = vec![Source::Held; c.neurons.len()];
        for (i, &n) in states.iter().enumerate() {
            sources[n] = Source::State(i);
        }
        for (j, n) in c.inputs().into_iter().enumerate() {
            sources[n] = Source::Input(j);
        }
        for &d in &c.dead_order {
            if c.neurons[d].rhs.is_some() && c.neurons[d].role == Role::Dead {
                sources[d] = Source::Dead;
            }
        }
        let ptr = module.target_config().pointer_type();
        let mut sig = module.make_signature();
        for _ in 0..4 {
            sig.params.push(AbiParam::new(ptr));
        }
        sig.params.push(AbiParam::new(types::I64));
        sig.returns.push(AbiParam::new(types::I64));
        let id = module.declare_anonymous_function(&sig)?;
        ctx.func.signature = sig;
        ctx.func.name = UserFuncName::user(1, id.as_u32());
        {
            let mut b = FunctionBuilder::new(&mut ctx.func, fctx);
            let block = b.create_block();
            b.append_block_params_for_function_params(block);
            b.switch_to_block(block);
            b.seal_block(block);
            let p = b.block_params(block);
            let (ptrs, steps) = ([p[0], p[1], p[2], p[3]], p[4]);
            // The results stored to `y`, for the finiteness check.
            let mut stored: Vec<Value> = Vec::new();
            let mut e = Emitter {
                f: self,
                module,
                helpers,
                calls: Vec::new(),
                sources,
                ptrs,
                state_buf: None,
                invariant: HashMap::new(),
                held: HashMap::new(),
                memo: HashMap::new(),
                neurons: HashMap::new(),
                free: c.exprs.neuron_free(),
            };
            let n = states.len();
            // Pairs halve the number of divisions, which bounds the throughput of larger
            // circuits; packing and unpacking lengthen the chain of dependent operations, which
            // bounds tiny ones.
            let width = if n < PAIR_MIN { 1 } else { 2 };
            let groups: Vec<Group> = (0..n).step_by(width).map(|i| Group { i, len: (n - i).min(width) }).collect();
            let memory = n >= MEMORY_MIN;
            debug_assert_eq!(scratch_len(n) > 0, memory);
            // In memory: the stage states alternate between the state slots of `values` (A) and
            // scratch (B); RK4's running sum and k2 follow in scratch.
            let y_buf = Buf { ptr: Y, base: 0 };
            let a_buf = Buf { ptr: VALUES, base: 0 };
            let b_buf = Buf { ptr: VALUES, base: scratch };
            let acc_buf = Buf { ptr: VALUES, base: scratch + n };
            let k2_buf = Buf { ptr: VALUES, base: scratch + 2 * n };
            // One step per pass of `step_block`, its first parameter the steps left (this one
            // included); every value of a step is made in that block, so none outlives it. A
            // small circuit's RK4 state goes from step to step as the block's other parameters
            // (each state, then each group), not through `y`: a store and a load fewer on the
            // chain of dependent operations that is the step's time.
            let carry = !memory && method == Method::Rk4;
            let step_block = b.create_block();
            let left = b.append_block_param(step_block, types::I64);
            let mut args: Vec<BlockArg> = vec![steps.into()];
            let (mut y, mut y_groups) = (Vec::new(), Vec::new());
            if carry {
                for i in 0..n {
                    args.push(e.load(&mut b, types::F64, Y, i).into());
                    y.push(b.append_block_param(step_block, types::F64));
                }
                for g in &groups {
                    args.push(e.load(&mut b, g.ty(), Y, g.i).into());
                    y_groups.push(b.append_block_param(step_block, g.ty()));
                }
            }
            b.ins().jump(step_block, &args);
            b.switch_to_block(step_block);
            if !memory && !carry {
                y = (0..n).map(|i| e.load(&mut b, types::F64, Y, i)).collect();
            }
            // The next step's parameters, when carried.
            let mut next_args: Vec<BlockArg> = Vec::new();
            let mut next_groups: Vec<BlockArg> = Vec::new();
            match method {
                Method::Euler => {
                    if memory {
                        for &g in &groups {
                            let v = e.load(&mut b, g.ty(), Y, g.i);
                            e.store(&mut b, v, VALUES, g.i);
                        }
                    }
                    e.begin_stage(&mut b, &y, memory.then_some(a_buf), 0, &states);
                    let one = b.ins().f64const(1.0);
                    for &g in &groups {
                        let r = e.rhs(&mut b, g, 0, &states);
                        let rv = g.pack(&mut b, &r);
                        let yv = e.load(&mut b, g.ty(), Y, g.i);
                        let alpha = e.load(&mut b, g.ty(), AUXP, self.aux.alpha(g.i));
                        let d = e.drive(&mut b, g, 0, &states, yv, Some(&r));
                        let m = b.ins().fmul(alpha, d);
                        let moved = b.ins().fadd(yv, m);
                        let onev = g.splat(&mut b, one);
                        let eq = b.ins().fcmp(FloatCC::Equal, alpha, onev);
                        let v = if g.len == 1 {
                            b.ins().select(eq, rv, moved)
                        } else {
                            let mask = b.ins().bitcast(types::F64X2, MemFlagsData::new(), eq);
                            b.ins().bitselect(mask, rv, moved)
                        };
                        e.store(&mut b, v, Y, g.i);
                        stored.push(v);
                    }
                }
                _ => {
                    // solve::rk4's arithmetic: stage drives d, `y + c * d` for the next stage's
                    // state, the per-state constants `c1`, `c3`, `c4` from `aux`.
                    let two = b.ins().f64const(2.0);
                    let reads = [y_buf, a_buf, b_buf, a_buf];
                    let writes = [a_buf, b_buf, a_buf, y_buf];
                    let mut cur = y.clone();
                    let mut curv: Vec<Option<Value>> = vec![None; groups.len()];
                    let mut acc: Vec<Value> = Vec::with_capacity(groups.len());
                    let mut k2: Vec<Value> = Vec::with_capacity(groups.len());
                    for stage in 0..4 {
                        let time = [0, 1, 1, 2][stage];
                        e.begin_stage(&mut b, &cur, memory.then_some(reads[stage]), time, &states);
                        let mut next = Vec::with_capacity(n);
                        // c1 for stages 1 and 2, c3 for stage 3, c4 for the final sum.
                        let coef = [0, 0, 1, 2][stage];
                        for (gi, &g) in groups.iter().enumerate() {
                            let yv = if carry { y_groups[gi] } else { e.load(&mut b, g.ty(), Y, g.i) };
                            let cv = match (memory, curv[gi]) {
                                (false, Some(v)) => v,
                                (false, None) => yv,
                                (true, _) => e.load(&mut b, g.ty(), reads[stage].ptr, reads[stage].base + g.i),
                            };
                            let d = e.drive(&mut b, g, time, &states, cv, None);
                            let c = e.load(&mut b, g.ty(), AUXP, self.aux.rk4(coef, g.i));
                            match stage {
                                0 if memory => e.store(&mut b, d, acc_buf.ptr, acc_buf.base + g.i),
                                0 => acc.push(d),
                                1 if memory => e.store(&mut b, d, k2_buf.ptr, k2_buf.base + g.i),
                                1 => k2.push(d),
                                _ => {
                                    let (a, k2v) = if memory {
                                        (
                                            e.load(&mut b, g.ty(), acc_buf.ptr, acc_buf.base + g.i),
                                            e.load(&mut b, g.ty(), k2_buf.ptr, k2_buf.base + g.i),
                                        )
                                    } else {
                                        (acc[gi], k2[gi])
                                    };
                                    if stage == 2 {
                                        let s = b.ins().fadd(k2v, d);
                                        let twov = g.splat(&mut b, two);
                                        let s2 = b.ins().fmul(twov, s);
                                        let a = b.ins().fadd(a, s2);
                                        if memory {
                                            e.store(&mut b, a, acc_buf.ptr, acc_buf.base + g.i);
                                        } else {
                                            acc[gi] = a;
                                        }
                                    } else {
                                        let s = b.ins().fadd(a, d);
                                        let m = b.ins().fmul(c, s);
                                        let nv = b.ins().fadd(yv, m);
                                        e.store(&mut b, nv, Y, g.i);
                                        stored.push(nv);
                                        if carry {
                                            let mut lanes = Vec::with_capacity(g.len);
                                            g.unpack(&mut b, nv, &mut lanes);
                                            next_args.extend(lanes.into_iter().map(BlockArg::from));
                                            next_groups.push(nv.into());
                                        }
                                    }
                                }
                            }
                            if stage < 3 {
                                let m = b.ins().fmul(c, d);
                                let nv = b.ins().fadd(yv, m);
                                if memory {
                                    e.store(&mut b, nv, writes[stage].ptr, writes[stage].base + g.i);
                                } else {
                                    curv[gi] = Some(nv);
                                    g.unpack(&mut b, nv, &mut next);
                                }
                            }
                        }
                        cur = next;
                    }
                }
            }
            // Finite: `v - v` is 0 for every finite v and NaN for infinities and NaNs, so the
            // sum of those is 0 exactly when every new state is finite. Summed as a balanced
            // tree (pairs of vectors, then the lanes), so the check is a short chain beside the
            // step's own: a chain as long as the state held the next step back.
            let zero = b.ins().f64const(0.0);
            let (mut pairs, mut singles): (Vec<Value>, Vec<Value>) = (Vec::new(), Vec::new());
            for v in stored {
                let d = b.ins().fsub(v, v);
                if b.func.dfg.value_type(d) == types::F64X2 { pairs.push(d) } else { singles.push(d) }
            }
            let tree = |b: &mut FunctionBuilder, mut level: Vec<Value>| -> Option<Value> {
                while level.len() > 1 {
                    level =
                        level.chunks(2).map(|c| if c.len() == 2 { b.ins().fadd(c[0], c[1]) } else { c[0] }).collect();
                }
                level.pop()
            };
            if let Some(p) = tree(&mut b, pairs) {
                for lane in 0..2 {
                    singles.push(b.ins().extractlane(p, lane));
                }
            }
            let nonfinite = tree(&mut b, singles).unwrap_or(zero);
            let finite = b.ins().fcmp(FloatCC::Equal, nonfinite, zero);
            let rest = b.ins().iadd_imm_s(left, -1);
            let (more, exit) = (b.create_block(), b.create_block());
            b.append_block_param(exit, types::I64);
            // Steps taken: `steps - rest`, whether all of them or up to a non-finite state.
            let taken = b.ins().isub(steps, rest);
            b.ins().brif(finite, more, &[], exit, &[taken.into()]);
            b.switch_to_block(more);
            b.seal_block(more);
            let mut again: Vec<BlockArg> = vec![rest.into()];
            again.extend(next_args);
            again.extend(next_groups);
            b.ins().brif(rest, step_block, &again, exit, &[taken.into()]);
            b.seal_block(step_block);
            b.switch_to_block(exit);
            b.seal_block(exit);
            let taken = b.block_params(exit)[0];
            b.ins().return_(&[taken]);
            b.finalize(e.module.target_config());
        }
        let r = module.define_function(id, ctx);
        module.clear_context(ctx);
        r?;
        Ok(id)
    }
}
