//! The accuracy-cost study's measurements, at CI size: the Alfven wave's L1 error falls with
//! resolution at order >= 1.5 with M6 (issue 6; second order expected, SPEC.md 6.6), the
//! Pareto front is what it claims to be, and cleaning lowers the divergence error it is for;
//! and it times specialised variants (`variants::FORCE_TABLE`), as its report says.
use spmhd::config::Physics;
use spmhd::kernels::KernelKind;
use spmhd::study::accuracy_cost::{alfven, cheapest, cleaning, pareto};

#[test]
fn alfven_error_falls_at_second_order_with_m6() {
    let a = alfven(2, KernelKind::M6, 1.0, 16, "", |_: &mut Physics| {});
    let b = alfven(2, KernelKind::M6, 1.0, 32, "", |_: &mut Physics| {});
    let order = spmhd::analysis::order(a.error, b.error, 2.0, 1.0);
    println!(
        "M6: {:.3e} -> {:.3e}, order {order:.2}; {:.2} s, {:.2} s",
        a.error, b.error, a.wall, b.wall
    );
    assert!(order >= 1.5, "order {order:.2}");
    // the study times specialised variants (variants::FORCE_TABLE), not the general one
    assert!(
        a.specialised && b.specialised,
        "the Alfven wave runs a specialised variant"
    );
    // a finer run costs more: more particles and more steps
    assert!(b.particles > 3 * a.particles && b.steps > a.steps);
    // the peak is read from /proc: where there is one, it must be a real figure, not NaN
    if std::path::Path::new("/proc/self/status").exists() {
        assert!(a.peak_mb > 0.0, "peak memory {} MB", a.peak_mb);
    }
}

#[test]
fn the_pareto_front_holds_no_dominated_point() {
    let pts: Vec<_> = [16, 24, 32]
        .iter()
        .flat_map(|&nx| {
            [KernelKind::M4, KernelKind::WendlandC4]
                .into_iter()
                .map(move |k| alfven(2, k, k.default_hfact(), nx, "", |_: &mut Physics| {}))
        })
        .collect();
    assert!(
        pts.iter().all(|p| p.specialised),
        "every kernel's Alfven wave runs a specialised variant"
    );
    let refs: Vec<_> = pts.iter().collect();
    let front = pareto(&refs);
    assert!(!front.is_empty());
    for &i in &front {
        for p in &refs {
            assert!(
                !(p.wall < refs[i].wall && p.error < refs[i].error),
                "{} dominates front point {}",
                p.label(),
                refs[i].label()
            );
        }
    }
    // the cheapest point for the loosest target is on the front
    let loose = refs.iter().map(|p| p.error).fold(0.0, f64::max);
    let c = cheapest(&refs, loose).unwrap();
    assert!(front.iter().any(|&i| std::ptr::eq(refs[i], c)));
}

#[test]
fn damped_cleaning_lowers_the_divergence_error_and_over_cleaning_costs_steps() {
    let off = cleaning(32, None);
    let on = cleaning(32, Some((0.2, 1.0)));
    let over = cleaning(32, Some((0.2, 4.0)));
    assert!(
        off.specialised && on.specialised,
        "the cleaning sweep runs specialised variants"
    );
    assert!(on.error < 0.8 * off.error, "{:e} vs {:e}", on.error, off.error);
    assert!(over.error < on.error);
    // over-cleaning by f raises c_h by f, and the Courant step falls with it
    assert!(over.steps > 3 * on.steps, "{} vs {}", over.steps, on.steps);
}
