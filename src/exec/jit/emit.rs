//! What both code generators emit alike: the builtins (inline, or as calls to helpers that apply
//! exactly the interpreter's functions) and the slot addressing. `codegen.rs` (the chunks) and
//! `fused.rs` (whole steps) both build on it, and neither on the other's internals.

use crate::ir::Func;
use cranelift_codegen::ir::condcodes::FloatCC;
use cranelift_codegen::ir::{FuncRef, InstBuilder, Value};
use cranelift_frontend::FunctionBuilder;
use cranelift_jit::JITModule;
use cranelift_module::{FuncId, Module};

// The builtins that are calls: each applies exactly the function the interpreter applies.
extern "C" fn rnnc_tanh(x: f64) -> f64 {
    Func::Tanh.apply([x, 0.0, 0.0])
}
extern "C" fn rnnc_sigmoid(x: f64) -> f64 {
    Func::Sigmoid.apply([x, 0.0, 0.0])
}
extern "C" fn rnnc_exp(x: f64) -> f64 {
    Func::Exp.apply([x, 0.0, 0.0])
}
extern "C" fn rnnc_sin(x: f64) -> f64 {
    Func::Sin.apply([x, 0.0, 0.0])
}
extern "C" fn rnnc_cos(x: f64) -> f64 {
    Func::Cos.apply([x, 0.0, 0.0])
}

/// The builtins compiled as calls, with their symbol names and helpers.
pub(super) const CALLED: [(Func, &str, extern "C" fn(f64) -> f64); 5] = [
    (Func::Tanh, "rnnc_tanh", rnnc_tanh),
    (Func::Sigmoid, "rnnc_sigmoid", rnnc_sigmoid),
    (Func::Exp, "rnnc_exp", rnnc_exp),
    (Func::Sin, "rnnc_sin", rnnc_sin),
    (Func::Cos, "rnnc_cos", rnnc_cos),
];

/// The builtins compiled as calls, declared in a module.
pub(crate) type Helpers = [(Func, FuncId)];

/// Applies builtin `f` to `args` (the first `f.arity()` are used), as the interpreter does.
pub(crate) fn builtin(
    b: &mut FunctionBuilder,
    module: &mut JITModule,
    helpers: &Helpers,
    refs: &mut Vec<(Func, FuncRef)>,
    f: Func,
    args: [Value; 3],
) -> Value {
    let [x, y, z] = args;
    match f {
        Func::Abs => b.ins().fabs(x),
        Func::Step => {
            let zero = b.ins().f64const(0.0);
            let one = b.ins().f64const(1.0);
            let ge = b.ins().fcmp(FloatCC::GreaterThanOrEqual, x, zero);
            b.ins().select(ge, one, zero)
        }
        Func::Min => min(b, x, y),
        Func::Max => max(b, x, y),
        Func::Clamp => {
            let m = max(b, x, y);
            min(b, m, z)
        }
        Func::Tanh | Func::Sigmoid | Func::Exp | Func::Sin | Func::Cos => {
            let r = match refs.iter().find(|(g, _)| *g == f) {
                Some(&(_, r)) => r,
                None => {
                    let (_, fid) = helpers.iter().find(|(g, _)| *g == f).expect("every called builtin has a helper");
                    let r = module.declare_func_in_func(*fid, b.func);
                    refs.push((f, r));
                    r
                }
            };
            let call = b.ins().call(r, &[x]);
            b.inst_results(call)[0]
        }
    }
}

/// Byte offset of f64 slot `k` (the plan keeps `8 * k` within i32).
pub(crate) fn offset(k: u32) -> i32 {
    (k as i32) * 8
}

/// Rust's `f64::min` as x86-64 computes it: `b` if `a` is NaN, else `b < a ? b : a` (so the
/// non-NaN operand wins, and of two equal values, zeros of either sign included, `a`).
pub(crate) fn min(b: &mut FunctionBuilder, x: Value, y: Value) -> Value {
    let lt = b.ins().fcmp(FloatCC::LessThan, y, x);
    let m = b.ins().select(lt, y, x);
    let nan = b.ins().fcmp(FloatCC::Unordered, x, x);
    b.ins().select(nan, y, m)
}

/// Rust's `f64::max` likewise: `b` if `a` is NaN, else `b > a ? b : a`.
pub(crate) fn max(b: &mut FunctionBuilder, x: Value, y: Value) -> Value {
    let gt = b.ins().fcmp(FloatCC::GreaterThan, y, x);
    let m = b.ins().select(gt, y, x);
    let nan = b.ins().fcmp(FloatCC::Unordered, x, x);
    b.ins().select(nan, y, m)
}
