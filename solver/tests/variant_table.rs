//! The tables of specialised variants (`variants::FORCE_TABLE`, `DENSITY_TABLE`) hold what
//! the built-in scenes, the benchmarks and the timed study run: each of those runs its
//! scheme's own specialised code, not the general variant. (Any other combination runs the
//! general one, with the same bits: `every_variant.rs`.) A failure names the set to add.
use spmhd::config::*;
use spmhd::kernels::KernelKind;
use spmhd::plan::Plan;
use spmhd::setups::problems;

fn assert_specialised(what: &str, ph: &Physics, kernel: KernelKind, dim: usize) {
    let plan = Plan::new(ph, kernel, dim).unwrap_or_else(|e| panic!("{what}: {}", e.0));
    for (lp, specialised, effects) in [
        (
            "force",
            plan.force.is_specialised(),
            format!("{:?}", plan.effects.force),
        ),
        (
            "density",
            plan.density.is_specialised(),
            format!("{:?}", plan.effects.density),
        ),
    ] {
        assert!(
            specialised,
            "{what}: the {lp} loop runs the general variant; add ({}, {dim}, {effects}) to solver/ops/src/variants.rs",
            kernel.name()
        );
    }
}

#[test]
fn every_built_in_scene_runs_specialised_loops() {
    for (name, _) in spmhd::scene::BUILTIN {
        let s = spmhd::scene::load(name).unwrap();
        assert_specialised(name, &s.physics, s.numerics.kernel, s.dim());
    }
}

#[test]
fn the_benchmarks_run_specialised_loops() {
    // bench_steps: Orszag-Tang 2D and 3D with each switch
    for (d, base) in [
        (2, problems::orszag_tang_2d(16).physics),
        (3, problems::orszag_tang_3d(8).physics),
    ] {
        assert_specialised("bench_steps --switch constant", &base, KernelKind::M4, d);
        let with = |switch: ViscositySwitch| {
            let mut ph = base.clone();
            ph.viscosity.as_mut().unwrap().switch = switch;
            ph
        };
        let mm = with(ViscositySwitch::MorrisMonaghan {
            alpha_min: 0.1,
            alpha_max: 1.0,
        });
        assert_specialised("bench_steps --switch mm", &mm, KernelKind::M4, d);
        if d == 3 {
            let cd = with(ViscositySwitch::CullenDehnen {
                alpha_min: 0.0,
                alpha_max: 1.0,
            });
            assert_specialised("bench_steps --switch peers (3D)", &cd, KernelKind::M4, d);
        }
    }
    // bench_kernels and twin_counts: the twins' effects, every kernel, 2D and 3D
    for k in KernelKind::ALL {
        for d in [2, 3] {
            for e in [
                spmhd_twins::force::full_mhd_effects(),
                spmhd_twins::force::hydro_effects(),
            ] {
                let form = spmhd::variants::force_form(k, d, &e).unwrap();
                assert!(form.is_specialised(), "bench_kernels: {k:?} {d}D {:?}", e.enabled());
            }
            let form = spmhd::variants::density_form(k, d, &spmhd_twins::density::effects()).unwrap();
            assert!(form.is_specialised(), "bench_kernels: density {k:?} {d}D");
        }
    }
}

#[test]
fn the_accuracy_cost_study_times_specialised_loops() {
    use spmhd::study::accuracy_cost::DISSIPATION;
    let wave = |d: usize| {
        if d == 3 {
            problems::alfven_wave_3d(8).physics
        } else {
            problems::alfven_wave_2d(8).physics
        }
    };
    for k in KernelKind::ALL {
        assert_specialised("accuracy-cost: Alfven 2D", &wave(2), k, 2);
    }
    for k in [KernelKind::M4, KernelKind::WendlandC4] {
        assert_specialised("accuracy-cost: Alfven 3D", &wave(3), k, 3);
    }
    for (name, edit) in DISSIPATION {
        let mut ph = wave(2);
        edit(&mut ph);
        assert_specialised(&format!("accuracy-cost: {name}"), &ph, KernelKind::M4, 2);
    }
    let mut advection = problems::divergence_advection(8, true, false).physics;
    assert_specialised("accuracy-cost: cleaning", &advection, KernelKind::M4, 2);
    advection.cleaning = None;
    assert_specialised("accuracy-cost: no cleaning", &advection, KernelKind::M4, 2);
}
