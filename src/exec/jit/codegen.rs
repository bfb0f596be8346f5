//! Phase 2 of the JIT: each planned chunk as one cranelift function
//! `fn(values: *mut f64, params: *const f64, out: *mut f64)`.

use super::JitError;
use super::emit::{CALLED, builtin, offset};
use super::fused::{Fused, FusedFn};
use super::plan::{Inst, Plan};
use crate::ir::Func;
use crate::solve::Method;
use cranelift_codegen::Context;
use cranelift_codegen::ir::{AbiParam, FuncRef, InstBuilder, MemFlagsData, UserFuncName, Value, types};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{FuncId, Linkage, Module, default_libcall_names};

/// A compiled chunk. Calling it is sound when `values`, `params` and `out` point to at least
/// [`Plan::values_len`], [`Plan::params_len`] and [`Plan::out_len`] f64s (the code reads and
/// writes only inside those; `params` is only read) and no other reference to them is in use.
pub(crate) type ChunkFn = unsafe extern "C" fn(values: *mut f64, params: *const f64, out: *mut f64);

/// A module holding the compiled chunks of a plan.
pub(crate) struct Compiled {
    /// Owns the code: every pointer in `dead`, `out`, `drive` and `fused` is valid while it
    /// lives.
    pub module: JITModule,
    /// The dead-neuron chunks, in order.
    pub dead: Vec<ChunkFn>,
    /// The right-hand-side chunks, in order.
    pub out: Vec<ChunkFn>,
    /// The drive chunks, in order.
    pub drive: Vec<ChunkFn>,
    /// The fused Euler and RK4 steps, when asked for.
    pub fused: Option<(FusedFn, FusedFn)>,
}

/// A JIT module for the host, optimising for speed, with the helpers registered.
fn new_module() -> Result<JITModule, JitError> {
    let mut flags = settings::builder();
    let set =
        |f: &mut settings::Builder, k: &str, v: &str| f.set(k, v).map_err(|e| JitError::Isa(format!("{k}={v}: {e}")));
    set(&mut flags, "opt_level", "speed")?;
    // Required by cranelift-jit: absolute relocations, calls that may be far away.
    set(&mut flags, "use_colocated_libcalls", "false")?;
    set(&mut flags, "is_pic", "false")?;
    set(&mut flags, "enable_verifier", if cfg!(debug_assertions) { "true" } else { "false" })?;
    let isa = cranelift_native::builder()
        .map_err(|e| JitError::Isa(e.to_string()))?
        .finish(settings::Flags::new(flags))
        .map_err(|e| JitError::Isa(e.to_string()))?;
    let mut builder = JITBuilder::with_isa(isa, default_libcall_names());
    for (_, name, f) in CALLED {
        builder.symbol(name, f as *const u8);
    }
    Ok(JITModule::new(builder))
}

/// Compiles every chunk of `plan`. A panic inside cranelift (an internal error) is caught and
/// becomes [`JitError::Internal`].
pub(crate) fn compile(plan: &Plan, fused: Option<&Fused>) -> Result<Compiled, JitError> {
    let mut module = new_module()?;
    // The module is freed, never used again, if compilation unwinds, so a half-updated module
    // cannot be observed.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| compile_into(&mut module, plan, fused)))
        .unwrap_or_else(|payload| {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(JitError::Internal(msg))
        });
    match result {
        Ok(Fns { dead, out, drive, fused }) => Ok(Compiled { module, dead, out, drive, fused }),
        Err(e) => {
            // SAFETY: no pointer into the module has been handed out.
            unsafe { module.free_memory() };
            Err(e)
        }
    }
}

/// The entry points of a compiled plan.
struct Fns {
    dead: Vec<ChunkFn>,
    out: Vec<ChunkFn>,
    drive: Vec<ChunkFn>,
    fused: Option<(FusedFn, FusedFn)>,
}

fn compile_into(module: &mut JITModule, plan: &Plan, fused: Option<&Fused>) -> Result<Fns, JitError> {
    let mut unary = module.make_signature();
    unary.params.push(AbiParam::new(types::F64));
    unary.returns.push(AbiParam::new(types::F64));
    let mut helpers = Vec::new();
    for (f, name, _) in CALLED {
        helpers.push((f, module.declare_function(name, Linkage::Import, &unary)?));
    }
    let mut ctx = module.make_context();
    let mut fctx = FunctionBuilderContext::new();
    let mut ids: [Vec<FuncId>; 3] = Default::default();
    for (chunks, ids) in [&plan.dead, &plan.out, &plan.drive].into_iter().zip(&mut ids) {
        for chunk in chunks {
            ids.push(define(module, &mut ctx, &mut fctx, &helpers, chunk)?);
        }
    }
    let fused_ids = match fused {
        Some(f) => Some((
            f.define(module, &mut ctx, &mut fctx, &helpers, Method::Euler, plan.values_len)?,
            f.define(module, &mut ctx, &mut fctx, &helpers, Method::Rk4, plan.values_len)?,
        )),
        None => None,
    };
    module.finalize_definitions()?;
    let ptr = |id: &FuncId| {
        let code = module.get_finalized_function(*id);
        // SAFETY: `code` is a finalized function defined by `define` with the signature
        // (ptr, ptr, ptr) -> () in the ISA's default calling convention, which on the host is the
        // C convention; it stays valid while `module` lives (see `ChunkFn` for calling it).
        unsafe { std::mem::transmute::<*const u8, ChunkFn>(code) }
    };
    let fused_ptr = |id: &FuncId| {
        let code = module.get_finalized_function(*id);
        // SAFETY: as above, for a function defined by `Fused::define` with the signature
        // (ptr, ptr, ptr, ptr, i64) -> i64.
        unsafe { std::mem::transmute::<*const u8, FusedFn>(code) }
    };
    let fused = fused_ids.map(|(e, r)| (fused_ptr(&e), fused_ptr(&r)));
    let [dead, out, drive] = ids.map(|v| v.iter().map(ptr).collect());
    Ok(Fns { dead, out, drive, fused })
}

/// Defines one chunk as a function.
fn define(
    module: &mut JITModule,
    ctx: &mut Context,
    fctx: &mut FunctionBuilderContext,
    helpers: &[(Func, FuncId)],
    chunk: &[Inst],
) -> Result<FuncId, JitError> {
    let ptr = module.target_config().pointer_type();
    let mut sig = module.make_signature();
    for _ in 0..3 {
        sig.params.push(AbiParam::new(ptr));
    }
    let id = module.declare_anonymous_function(&sig)?;
    ctx.func.signature = sig;
    ctx.func.name = UserFuncName::user(0, id.as_u32());
    {
        let mut b = FunctionBuilder::new(&mut ctx.func, fctx);
        let block = b.create_block();
        b.append_block_params_for_function_params(block);
        b.switch_to_block(block);
        b.seal_block(block);
        let (values, params, out) = {
            let p = b.block_params(block);
            (p[0], p[1], p[2])
        };
        // In bounds and aligned by the plan's checks; never trapping.
        let mem = MemFlagsData::trusted();
        let mut refs: Vec<(Func, FuncRef)> = Vec::new();
        let mut vals: Vec<Value> = Vec::with_capacity(chunk.len());
        for inst in chunk {
            let v = |l: u32| vals[l as usize];
            let value = match *inst {
                Inst::Const(c) => b.ins().f64const(c),
                Inst::Load(k) => b.ins().load(types::F64, mem, values, offset(k)),
                Inst::Param(k) => b.ins().load(types::F64, mem.with_readonly(), params, offset(k)),
                Inst::LoadOut(k) => b.ins().load(types::F64, mem, out, offset(k)),
                Inst::Neg(x) => b.ins().fneg(v(x)),
                Inst::Add(x, y) => b.ins().fadd(v(x), v(y)),
                Inst::Sub(x, y) => b.ins().fsub(v(x), v(y)),
                Inst::Mul(x, y) => b.ins().fmul(v(x), v(y)),
                Inst::Div(x, y) => b.ins().fdiv(v(x), v(y)),
                Inst::Call(f, [x, y, z]) => builtin(&mut b, module, helpers, &mut refs, f, [v(x), v(y), v(z)]),
                Inst::Store(k, x) => {
                    b.ins().store(mem, v(x), values, offset(k));
                    v(x)
                }
                Inst::Out(k, x) => {
                    b.ins().store(mem, v(x), out, offset(k));
                    v(x)
                }
            };
            vals.push(value);
        }
        b.ins().return_(&[]);
        b.finalize(module.target_config());
    }
    let r = module.define_function(id, ctx);
    module.clear_context(ctx);
    r?;
    Ok(id)
}
