//! Where the generated neighbour loops' variants are compiled: once, in this crate.
//!
//! `density::select::<K, D>` and `force::select::<K, D>` name every valid combination of
//! their effects (about 300 for the force loop), and Rust compiles a generic function again in
//! each crate that instantiates it. Generic solver code (a `Simulation<K, D>` stepped by a
//! test, an example) that called them directly made every test binary compile all the force
//! variants again. These functions are not generic: they dispatch on the kernel's name and the
//! dimension, once per step, and link to the variants compiled here.
use crate::kernels::KernelKind;
use crate::ops::{density, force};
use crate::rt::{EffectError, Kernel, LaneIsa};

/// The kernel a type stands for, or an error naming the fix.
fn kind_of(name: &str) -> Result<KernelKind, EffectError> {
    KernelKind::ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| {
        EffectError(format!(
            "kernel `{name}` has no compiled loop variants: add it to `KernelKind` and to \
             solver/ops/src/variants.rs"
        ))
    })
}

/// `$f::<K, D>($arg)` for the kernel named `$name` and the dimension `$d`.
macro_rules! by_kernel_and_dim {
    ($name:expr, $d:expr, $($f:ident)::+, $arg:expr) => {{
        let kind = kind_of($name)?;
        crate::with_kernel!(kind, K => match $d {
            1 => $($f)::+::<K, 1>($arg),
            2 => $($f)::+::<K, 2>($arg),
            3 => $($f)::+::<K, 3>($arg),
            d => Err(EffectError(format!("no loops are generated for {d}D (1, 2 or 3)"))),
        })
    }};
}

/// Every lane form compiled, as (kernel, dimension, instruction set, its `select_lanes_*`
/// function), written once: `LANE_FORMS` and the dispatch to the generated functions are both
/// made from this list, so the solver cannot offer a form that was not compiled.
///
/// Why these: M4 runs its lane form in 2D and 3D in every set (on the EPYC host the force
/// loop's takes 0.24-0.45x its hand-written twin's time, bench_kernels). The other kernels'
/// scalar 3D force loop with MHD took 1.05-1.08x its twin's instructions (twin_counts): 23
/// accumulators spill on the 16 SSE2 registers. Their lane form, on AVX2 (which every
/// AVX-512 CPU has too), takes 0.42-0.43x the twin's instructions (callgrind, on a copy of
/// the 3D full-MHD loop) and 0.41-0.48x its time (bench_kernels, two runs). It costs a
/// compile of about 300 more force variants per kernel (this crate's release compile went
/// from 660 to 862 s, its test-profile peak from 12.0 to 17.0 GB), so it is compiled in 3D
/// and on AVX2 only: another set would cost as much again, and in 2D their scalar forms run
/// at 0.98-0.99x their twins' instructions. Elsewhere the scalar form runs. The two forms sum
/// the neighbours in another order, so on a CPU without AVX2 (or not x86-64) a 3D scene with
/// these kernels gets other bits, within round-off, than on one with it; M4's lane form has a
/// copy in every set, so its bits do not depend on the CPU.
macro_rules! lane_forms {
    ($forms:tt) => {
        lane_table!($forms);
        /// Each loop's compiled lane forms (`compiled::<loop>::get`).
        mod compiled {
            lane_select!(density, $forms);
            lane_select!(force, $forms);
        }
    };
}

/// `LANE_FORMS` from the list.
macro_rules! lane_table {
    ([$(($kind:ident, $d:literal, $isa:ident, $sel:ident $(, $cfg:meta)?)),* $(,)?]) => {
        /// (kernel, dimension, instruction set) of every compiled lane form.
        pub const LANE_FORMS: &[(KernelKind, usize, LaneIsa)] = &[
            $($(#[$cfg])? (KernelKind::$kind, $d, LaneIsa::$isa),)*
        ];
    };
}

/// `mod $lp { fn get }`: loop `$lp`'s compiled lane form for (kernel, d, isa), if it is one.
macro_rules! lane_select {
    ($lp:ident, [$(($kind:ident, $d:literal, $isa:ident, $sel:ident $(, $cfg:meta)?)),* $(,)?]) => {
        pub mod $lp {
            use crate::kernels::KernelKind;
            use crate::ops::$lp::{EvalFn, Effects};
            use crate::rt::{EffectError, LaneIsa};
            pub fn get(kind: KernelKind, d: usize, e: &Effects, isa: LaneIsa) -> Option<Result<EvalFn, EffectError>> {
                match (kind, d, isa) {
                    $($(#[$cfg])? (KernelKind::$kind, $d, LaneIsa::$isa) =>
                        Some(crate::ops::$lp::$sel::<crate::kernels::$kind, $d>(e)),)*
                    _ => None,
                }
            }
        }
    };
}

lane_forms!([
    (M4, 2, Baseline, select_lanes_baseline),
    (M4, 3, Baseline, select_lanes_baseline),
    (M4, 2, Avx2, select_lanes_avx2, cfg(target_arch = "x86_64")),
    (M4, 3, Avx2, select_lanes_avx2, cfg(target_arch = "x86_64")),
    (M4, 2, Avx512, select_lanes_avx512, cfg(target_arch = "x86_64")),
    (M4, 3, Avx512, select_lanes_avx512, cfg(target_arch = "x86_64")),
    (M6, 3, Avx2, select_lanes_avx2, cfg(target_arch = "x86_64")),
    (WendlandC2, 3, Avx2, select_lanes_avx2, cfg(target_arch = "x86_64")),
    (WendlandC4, 3, Avx2, select_lanes_avx2, cfg(target_arch = "x86_64")),
]);

/// The error for a lane form that is not compiled, naming those that are.
fn not_compiled(lp: &str, kernel: &str, d: usize, isa: LaneIsa) -> EffectError {
    let forms: Vec<String> = LANE_FORMS
        .iter()
        .map(|(k, d, i)| format!("{} {d}D {}", k.name(), i.name()))
        .collect();
    EffectError(format!(
        "the {lp} loop's lane form is not compiled for `{kernel}` in {d}D in {}: only for {} \
         (solver/ops/src/variants.rs); use the scalar form",
        isa.name(),
        forms.join(", ")
    ))
}

/// The instruction sets in which the lane form for `kernel` in `d` is compiled and can run
/// here: this CPU has them and `LaneIsa::limit_to` allows them.
pub fn lane_isas(kernel: &str, d: usize) -> impl Iterator<Item = LaneIsa> + '_ {
    let cap = LaneIsa::best() as u8;
    LANE_FORMS
        .iter()
        .filter(move |(k, dim, isa)| k.name() == kernel && *dim == d && *isa as u8 <= cap && isa.available())
        .map(|&(_, _, isa)| isa)
}

/// The lane form's instruction set where the solver runs it for `kernel` in `d`: the widest
/// of `lane_isas`, or none (the scalar form).
pub fn lane_isa(kernel: &str, d: usize) -> Option<LaneIsa> {
    lane_isas(kernel, d).max_by_key(|&isa| isa as u8)
}

/// The density loop's variant for these effects, kernel `K::NAME`, dimension `d`: the lane
/// form where one is compiled (`lane_isa`), in the widest such set the CPU has.
pub fn density_eval(kernel: &str, d: usize, e: &density::Effects) -> Result<density::EvalFn, EffectError> {
    if let Some(isa) = lane_isa(kernel, d) {
        return density_lanes_eval(kernel, d, e, isa);
    }
    density_scalar_eval(kernel, d, e)
}

/// The density loop's variant in scalar form, for every kernel.
pub fn density_scalar_eval(kernel: &str, d: usize, e: &density::Effects) -> Result<density::EvalFn, EffectError> {
    by_kernel_and_dim!(kernel, d, density::select, e)
}

/// The density loop's lane form in an instruction set (the same bits in each).
pub fn density_lanes_eval(
    kernel: &str,
    d: usize,
    e: &density::Effects,
    isa: LaneIsa,
) -> Result<density::EvalFn, EffectError> {
    compiled::density::get(kind_of(kernel)?, d, e, isa).unwrap_or_else(|| Err(not_compiled("density", kernel, d, isa)))
}

/// The force loop's variant: the lane form where one is compiled (`lane_isa`; on the step's list, whose
/// margin leaves ~10% of its entries beyond the support), in the widest instruction set the
/// CPU has; the scalar form elsewhere.
pub fn force_eval(kernel: &str, d: usize, e: &force::Effects) -> Result<force::EvalFn, EffectError> {
    if let Some(isa) = lane_isa(kernel, d) {
        return force_lanes_eval(kernel, d, e, isa);
    }
    force_scalar_eval(kernel, d, e)
}

/// The force loop's lane form in an instruction set (the same bits in each; bench_kernels
/// times both).
pub fn force_lanes_eval(
    kernel: &str,
    d: usize,
    e: &force::Effects,
    isa: LaneIsa,
) -> Result<force::EvalFn, EffectError> {
    compiled::force::get(kind_of(kernel)?, d, e, isa).unwrap_or_else(|| Err(not_compiled("force", kernel, d, isa)))
}

/// The force loop's variant in scalar form (one neighbour at a time), for every kernel.
pub fn force_scalar_eval(kernel: &str, d: usize, e: &force::Effects) -> Result<force::EvalFn, EffectError> {
    by_kernel_and_dim!(kernel, d, force::select, e)
}

/// The name of kernel type `K`, if it is the built-in kernel of that name (a kernel of one's
/// own that took a built-in's name would otherwise run the built-in's loops).
fn builtin_name<K: Kernel>() -> Result<&'static str, EffectError> {
    let kind = kind_of(K::NAME)?;
    let builtin = crate::with_kernel!(kind, B => std::any::TypeId::of::<B>());
    if builtin == std::any::TypeId::of::<K>() {
        Ok(K::NAME)
    } else {
        Err(EffectError(format!(
            "kernel type {} is named `{}`, like a built-in kernel: give it a name of its own",
            std::any::type_name::<K>(),
            K::NAME
        )))
    }
}

/// `density_eval` for a kernel type.
pub fn density_of<K: Kernel, const D: usize>(e: &density::Effects) -> Result<density::EvalFn, EffectError> {
    density_eval(builtin_name::<K>()?, D, e)
}

/// `force_eval` for a kernel type.
pub fn force_of<K: Kernel, const D: usize>(e: &force::Effects) -> Result<force::EvalFn, EffectError> {
    force_eval(builtin_name::<K>()?, D, e)
}
