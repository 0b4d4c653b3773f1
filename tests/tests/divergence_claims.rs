//! The claims of the divergence study (`spmhd study divergence`) that hold at CI resolution,
//! computed by the same functions that write the report.
use spmhd::study::divergence;
use spmhd::study::StudyOptions;

#[test]
fn conjugate_cleaning_never_creates_energy_at_a_density_jump_and_the_non_conjugate_pair_does() {
    // TP12 abstract / TPB16: with conjugate operators E_mag + E_psi never increases (cleaning
    // alone, sigma >= 0); PM05's difference/difference pairing is unstable at density jumps.
    let r = divergence::density_jump(32, 300, 0.2, &StudyOptions::numbers_only());
    assert_eq!(r.len(), 3);
    for e in &r[..2] {
        assert!(
            e.max_rise <= 1e-10,
            "{}: E_mag + E_psi rose by {:e}",
            e.label,
            e.max_rise
        );
        let (e0, e1) = (e.energy[0].1, e.energy.last().unwrap().1);
        assert!(e1 < e0, "{}: the damping must remove energy", e.label);
    }
    assert!(
        r[2].max_rise > 1e-3,
        "{}: expected growth, got {:e}",
        r[2].label,
        r[2].max_rise
    );
}

#[test]
fn the_damping_sweep_has_its_optimum_between_0_15_and_0_4() {
    // TP12 abstract: the optimal damping in 2D is sigma = 0.2-0.3; the bound [0.15, 0.4]
    let sigmas: Vec<f64> = (0..=10).map(|i| i as f64 / 10.0).collect();
    let sw = divergence::sigma_sweep(32, 0.5, &sigmas, &StudyOptions::numbers_only());
    println!("{:?}", sw.points);
    assert!((0.15..=0.4).contains(&sw.optimum), "optimum sigma = {}", sw.optimum);
    // and damping helps at all: sigma = 0 is clearly worse than the optimum
    let at = |s: f64| sw.points.iter().find(|p| (p.0 - s).abs() < 1e-9).unwrap().1;
    assert!(at(0.0) > 2.0 * at(sw.optimum));
}

#[test]
fn over_cleaned_constrained_cleaning_beats_resistivity_twice_and_no_control_tenfold_on_orszag_tang() {
    // TP12 abstract: average h|div B|/|B| of 0.1-1% with cleaning, "up to an order of magnitude
    // better than artificial resistivity". Issue 5's bounds at t = 0.5, nx = 64, with the
    // cleaning runs keeping the resistivity-only run's resistivity (alpha_B = 0.1). They hold
    // with c_h = 4 v_fast; with c_h = v_fast the ratio to resistivity is 0.8 (see the report).
    let r = divergence::orszag_tang(64, 0.5, &[0, 1, 5], &StudyOptions::numbers_only());
    let (none, res, over) = (r.mean(0), r.mean(1), r.mean(2));
    println!("none {none:.3e}, resistivity {res:.3e}, over-cleaned {over:.3e}");
    assert!(over <= 0.5 * res, "cleaning {over:.3e} vs resistivity {res:.3e}");
    assert!(over <= 0.1 * none, "cleaning {over:.3e} vs no control {none:.3e}");
    assert!(over < 0.01, "cleaning {over:.3e} not below 1%");
}
