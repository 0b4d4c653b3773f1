//! Where the generated neighbour loops' variants are compiled: once, in this crate.
//!
//! `density::select::<K, D>` and `force::select::<K, D>` name every valid combination of
//! their effects (about 300 for the force loop), and Rust compiles a generic function again in
//! each crate that instantiates it. Generic solver code (a `Simulation<K, D>` stepped by a
//! test, an example) that called them directly made every test binary compile all the force
//! variants again. These functions are not generic: they dispatch on the kernel's name and the
//! dimension, once per step, and link to the variants compiled here.
use crate::kernels::{KernelKind, M4};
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

/// Where the solver runs a loop's lane form (four neighbours at a time, the same terms per
/// pair): M4 in 2D and 3D. On the EPYC host, on AVX2 registers (`Avx2Lanes`), the force
/// loop's lane form takes 0.50x (2D) and 0.46x (3D) its hand-written twin's time and the
/// density loop's 0.56x and 0.42x (bench_kernels); the scalar forms take 0.98-1.07x. Other
/// kernels run the scalar form:
/// each (kernel, dimension) in lane form compiles about 600 more variants (two instruction
/// sets), and generating them all made the solver's build three times longer.
fn runs_lanes(kernel: &str, d: usize) -> bool {
    kernel == M4::NAME && (d == 2 || d == 3)
}

/// `$f::<M4, d>($e, $isa)` where `runs_lanes` (its arms: the pairs `runs_lanes` names), or an
/// error naming them.
macro_rules! lanes_by_dim {
    ($name:expr, $kernel:expr, $d:expr, $($f:ident)::+, $e:expr, $isa:expr) => {
        match (runs_lanes($kernel, $d), $d) {
            (true, 2) => $($f)::+::<M4, 2>($e, $isa),
            (true, 3) => $($f)::+::<M4, 3>($e, $isa),
            _ => Err(EffectError(format!(
                "the {} loop's lane form is compiled for M4 in 2D and 3D only, not for `{}` in {}D: \
                 use the scalar form, or add the pair to solver/ops/src/variants.rs",
                $name, $kernel, $d
            ))),
        }
    };
}

/// The density loop's variant for these effects, kernel `K::NAME`, dimension `d`: the lane
/// form where `runs_lanes`, in the widest instruction set the CPU has.
pub fn density_eval(kernel: &str, d: usize, e: &density::Effects) -> Result<density::EvalFn, EffectError> {
    if runs_lanes(kernel, d) {
        return density_lanes_eval(kernel, d, e, LaneIsa::best());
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
    lanes_by_dim!("density", kernel, d, density::select_lanes_in, e, isa)
}

/// The force loop's variant: the lane form where `runs_lanes` (on the step's list, whose
/// margin leaves ~10% of its entries beyond the support), in the widest instruction set the
/// CPU has; the scalar form elsewhere.
pub fn force_eval(kernel: &str, d: usize, e: &force::Effects) -> Result<force::EvalFn, EffectError> {
    if runs_lanes(kernel, d) {
        return force_lanes_eval(kernel, d, e, LaneIsa::best());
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
    lanes_by_dim!("force", kernel, d, force::select_lanes_in, e, isa)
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
