//! The conjugacy check (DSL.md item 8): a divergence and a gradient operator are conjugate
//! when  sum_a (m_a/rho_a) [ psi_a (div B)_a + B_a . (grad psi)_a ] = 0  for every field,
//! so that the energy cleaning takes from B goes into psi and is only removed by damping
//! (SPEC.md 3.2). This checks the identity on given operator outputs; the loops' own
//! `CONJUGATES` lists name the pairs that must pass it.
use crate::config::*;
use crate::derivs::Domain;
use crate::neighbours::{CellGrid, PairRule};
use crate::ops::force;
use crate::particles::Particles;
use crate::plan::{Plan, PsiSource};
use crate::rt::Kernel;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conjugacy {
    /// sum (m/rho) psi div B
    pub div_term: f64,
    /// sum (m/rho) B . grad psi
    pub grad_term: f64,
    /// sum (m/rho) (|psi div B| + |B . grad psi|): the scale the residual is judged against
    pub scale: f64,
}

impl Conjugacy {
    pub fn residual(&self) -> f64 {
        self.div_term + self.grad_term
    }
    /// |residual| / scale
    pub fn relative(&self) -> f64 {
        self.residual().abs() / self.scale
    }
    /// Conjugate to the given relative tolerance (round-off: about 1e-13 for double sums).
    pub fn holds(&self, tol: f64) -> bool {
        self.relative() <= tol
    }
}

/// The identity on operator outputs.
pub fn check(m: &[f64], rho: &[f64], b: &[[f64; 3]], psi: &[f64], div_b: &[f64], grad_psi: &[[f64; 3]]) -> Conjugacy {
    let mut c = Conjugacy {
        div_term: 0.0,
        grad_term: 0.0,
        scale: 0.0,
    };
    for a in 0..m.len() {
        let w = m[a] / rho[a];
        let d = w * psi[a] * div_b[a];
        let g = w * (b[a][0] * grad_psi[a][0] + b[a][1] * grad_psi[a][1] + b[a][2] * grad_psi[a][2]);
        c.div_term += d;
        c.grad_term += g;
        c.scale += d.abs() + g.abs();
    }
    c
}

/// Run the solver's own force loop with the cleaning operators of `op` on particles whose
/// rho, omega, h, B and psi are taken as given (they need not be consistent: the identity
/// is algebraic), and check the pair it uses. v is taken as zero so that the induction
/// term vanishes and d(B/rho)/dt = -(grad psi)/rho exactly.
pub fn check_cleaning_pair<K: Kernel, const D: usize>(p: &Particles, dom: &Domain, op: DivBOperator) -> Conjugacy {
    let n = p.len();
    let zero_v = vec![[0.0; 3]; n];
    let ones = vec![1.0; n];
    let zeros = vec![0.0; n];
    // the scheme of ideal MHD with this cleaning pair, as a run would have it
    let ph = Physics {
        mhd: true,
        cleaning: Some(Cleaning {
            div_b: op,
            ..Cleaning::default()
        }),
        ..Physics::default()
    };
    let plan = Plan::of::<K, D>(&ph).expect("the built-in kernels have every cleaning pair");
    let hmax = p.h.iter().cloned().fold(0.0, f64::max);
    let grid = CellGrid::<D>::build(&p.x, &dom.bnd, dom.lo, K::RADIUS * hmax);
    let nl = grid.list(&p.h, K::RADIUS, &dom.bnd, PairRule::MaxH);
    let inp = force::Inputs {
        x: &p.x,
        h: &p.h,
        m: &p.m,
        v: &zero_v,
        B: &p.b,
        rho: &p.rho,
        omega: &p.omega,
        P: &zeros,
        vwave: &zeros,
        u: &zeros,
        psi: &p.psi,
        alpha: &zeros,
        alpha_b: &zeros,
        f_borve: &ones,
    };
    let mut out = vec![force::Out::default(); n];
    force::run_with(
        &plan.force,
        &inp,
        &force::Params {
            beta_av: 2.0,
            alpha_u: 0.0,
        },
        &dom.bnd,
        &nl,
        &mut out,
    )
    .expect("a valid cleaning variant");
    let div: Vec<f64> = out
        .iter()
        .map(|o| match plan.psi_source {
            Some(PsiSource::SymmetricDivB) => o.div_b_sym,
            _ => o.div_b,
        })
        .collect();
    let grad: Vec<[f64; 3]> = out
        .iter()
        .zip(&p.rho)
        .map(|(o, r)| [-r * o.dbevol[0], -r * o.dbevol[1], -r * o.dbevol[2]])
        .collect();
    check(&p.m, &p.rho, &p.b, &p.psi, &div, &grad)
}
