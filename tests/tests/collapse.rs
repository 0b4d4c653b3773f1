//! The magnetised cloud-core collapse at CI size (the `collapse` scene at resolution 16,
//! 4,521 particles, the scene's individual time steps), with and without cleaning, to the
//! first-core density 1e-10 g/cm^3: the
//! talk's claim is that cleaning keeps the collapse stable and conserves momentum better
//! (TP12: up to 100x in their 3D runs). Each bound is the measured value with its margin.
use spmhd::study::{collapse, StudyOptions};

#[test]
fn cleaning_conserves_momentum_better_and_nothing_is_ejected() {
    let st = collapse::run_at(&StudyOptions::numbers_only(), &[16], 600.0).unwrap();
    let (_, with, without) = &st.runs[0];
    for n in [with, without] {
        eprintln!("{n:?}");
        assert!(n.failure.is_none(), "{}: {:?}", n.label, n.failure);
    }
    // the cleaned run reaches the first core (the run without cleaning is run to the same time)
    assert!(
        with.rho_max_cgs >= collapse::FIRST_CORE_G_CM3,
        "rho_max {:.2e}",
        with.rho_max_cgs
    );
    // no ejection: the densest 1% stay at the centre of mass, within a tenth of the sphere's
    // radius (4); measured 1.0e-4 and 1.6e-4 (the set-up is point-symmetric)
    for n in [with, without] {
        assert!(
            n.core_offset < 0.4,
            "{}: the dense core is {:.3} from the centre of mass",
            n.label,
            n.core_offset
        );
    }
    // momentum: max |sum m v| / sum m|v| at the blocks' ends over the run, measured 2.82e-6
    // with cleaning and 4.15e-6 without, a ratio of 1.47 (the pair kicks conserve it to
    // round-off across levels, and the sphere and the medium are point-symmetric lattices, so
    // the Borve term's errors cancel in mirror pairs: what is left is the gravity tree's and
    // the Borve term's); bound 1.1
    let ratio = without.momentum_max / with.momentum_max;
    assert!(ratio > 1.1, "momentum error without / with cleaning = {ratio:.3}");
    // and the divergence error is lower with cleaning: the largest mean h|div B|/|B| over the
    // run, measured 0.077 with and 0.110 without
    assert!(
        with.div_b_mean_max < without.div_b_mean_max,
        "{:.3e} vs {:.3e}",
        with.div_b_mean_max,
        without.div_b_mean_max
    );
}
