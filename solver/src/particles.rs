//! Particle storage, structure of arrays: one contiguous array per field. Vectors are stored
//! with three components whatever the dimension (v and B always have three, SPEC.md 8;
//! positions use the first d). Every field the generated loops read is a plain slice.
use rayon::prelude::*;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// the particle's place when the run began: its identity, since the simulation
    /// re-sorts particles in memory along a space-filling curve (`crate::ordering`)
    pub id: Vec<u64>,
    // evolved
    pub x: Vec<[f64; 3]>,
    pub v: Vec<[f64; 3]>,
    /// specific thermal energy
    pub u: Vec<f64>,
    /// B/rho, the evolved magnetic variable (Phantom's choice)
    pub bevol: Vec<[f64; 3]>,
    /// the cleaning variable: psi/c_h (TPB16, default) or psi (TP12 form)
    pub psi_ev: Vec<f64>,
    /// artificial viscosity parameter per particle
    pub alpha: Vec<f64>,
    /// Euler potentials (advected: constant on each particle), B = grad alpha_ep x grad beta_ep
    pub alpha_ep: Vec<f64>,
    pub beta_ep: Vec<f64>,
    pub m: Vec<f64>,
    pub h: Vec<f64>,
    // from the density loop
    pub rho: Vec<f64>,
    pub omega: Vec<f64>,
    pub div_v: Vec<f64>,
    pub curl_v: Vec<[f64; 3]>,
    /// D(div v)/Dt, for the Cullen-Dehnen switch
    pub ddivv_dt: Vec<f64>,
    // primitives
    pub p: Vec<f64>,
    pub cs: Vec<f64>,
    pub b: Vec<[f64; 3]>,
    pub vwave: Vec<f64>,
    pub c_h: Vec<f64>,
    pub psi: Vec<f64>,
    pub f_borve: Vec<f64>,
    pub alpha_b: Vec<f64>,
    // from the force loop
    pub dvdt: Vec<[f64; 3]>,
    pub dudt: Vec<f64>,
    pub dbevol: Vec<[f64; 3]>,
    pub div_b: Vec<f64>,
    pub div_b_sym: Vec<f64>,
    pub grad_b: Vec<[f64; 9]>,
    pub curl_b: Vec<[f64; 3]>,
    pub drhodt: Vec<f64>,
    pub vsig_max: Vec<f64>,
    /// the gravitational potential per unit mass (`crate::gravity`; G = 1)
    pub phi: Vec<f64>,
    /// self-gravity's grad-h term zeta/Omega of the particle's last evaluation (`crate::gravity`)
    pub zeta: Vec<f64>,
    // local rates
    pub dpsi: Vec<f64>,
    pub dalpha: Vec<f64>,
    /// the Cullen-Dehnen switch's target alpha of the last evaluation, which the next step
    /// moves alpha towards
    pub alpha_loc: Vec<f64>,
    /// d^2h/dt^2 from the last step's two rates of h (continuity): the second-order term of
    /// the next step's h prediction (`integrate.rs`)
    pub d2hdt2: Vec<f64>,
}

/// Calls `$m!(fields...)` with every per-particle field but `id` (one list for resizing,
/// counting bytes and permuting, so that a new field cannot be missed by one of them; the
/// restart test compares them all bit by bit).
#[doc(hidden)]
#[macro_export]
macro_rules! with_fields {
    ($m:ident) => {
        $m!(
            x, v, u, bevol, psi_ev, alpha, alpha_ep, beta_ep, m, h, rho, omega, div_v, curl_v, ddivv_dt, p, cs, b,
            vwave, c_h, psi, f_borve, alpha_b, dvdt, dudt, dbevol, div_b, div_b_sym, grad_b, curl_b, drhodt, vsig_max,
            phi, zeta, dpsi, dalpha, alpha_loc, d2hdt2
        )
    };
}

impl Particles {
    /// Particles with the evolved fields given and every derived field zero-sized to n.
    pub fn new(x: Vec<[f64; 3]>, m: Vec<f64>, h: Vec<f64>) -> Self {
        let n = x.len();
        let mut p = Particles {
            x,
            m,
            h,
            ..Default::default()
        };
        p.resize(n);
        p
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Give every field n entries (new entries zero, new ids the next numbers; alpha
    /// defaults set by the caller).
    pub fn resize(&mut self, n: usize) {
        macro_rules! rs {
            ($($f:ident),*) => { $( self.$f.resize(n, Default::default()); )* };
        }
        with_fields!(rs);
        let from = self.id.len() as u64;
        self.id.truncate(n);
        self.id.extend(from..n as u64);
    }

    /// Become a copy of `other`, reusing this set's allocations (a memcpy, without the
    /// allocation and page faults of a clone).
    pub fn copy_from(&mut self, other: &Particles) {
        macro_rules! cp {
            ($($f:ident),*) => { $( self.$f.clone_from(&other.$f); )* };
        }
        with_fields!(cp);
        self.id.clone_from(&other.id);
    }

    /// Bytes the particle arrays hold (their capacity), all fields.
    pub fn bytes(&self) -> usize {
        macro_rules! by {
            ($($f:ident),*) => { 0 $( + self.$f.capacity() * std::mem::size_of_val(&self.$f.first().copied().unwrap_or_default()) )* };
        }
        with_fields!(by) + self.id.capacity() * 8
    }

    /// Move particle `order[i]` to place i, in every field that holds one entry per particle
    /// (a field a run does not use may be empty; it stays so). `order` must name every
    /// particle once: anything else is refused, and the particles are left as they were.
    pub fn permute(&mut self, order: &[u32]) -> Result<(), String> {
        let n = self.len();
        if order.len() != n {
            return Err(format!(
                "a permutation of {n} particles needs {n} entries, not {}",
                order.len()
            ));
        }
        let mut seen = vec![false; n];
        for (place, &i) in order.iter().enumerate() {
            match seen.get_mut(i as usize) {
                Some(s) if !*s => *s = true,
                Some(_) => return Err(format!("order[{place}] = {i} names a particle a second time")),
                None => return Err(format!("order[{place}] = {i} is not a particle (there are {n})")),
            }
        }
        macro_rules! pm {
            ($($f:ident),*) => { $(
                if self.$f.len() == n {
                    self.$f = order.par_iter().with_min_len(4096).map(|&i| self.$f[i as usize]).collect();
                }
            )* };
        }
        with_fields!(pm);
        pm!(id);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::Particles;

    fn three() -> Particles {
        Particles::new(
            vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            vec![1.0, 2.0, 3.0],
            vec![0.5; 3],
        )
    }

    #[test]
    fn permute_moves_every_field_and_the_ids() {
        let mut p = three();
        p.permute(&[2, 0, 1]).unwrap();
        assert_eq!(p.m, [3.0, 1.0, 2.0]);
        assert_eq!(p.x[0], [2.0, 0.0, 0.0]);
        assert_eq!(p.id, [2, 0, 1]);
    }

    #[test]
    fn permute_refuses_what_is_not_a_permutation_and_changes_nothing() {
        for (order, says) in [
            (&[0u32, 1][..], "needs 3 entries"),
            (&[0, 1, 1][..], "a second time"),
            (&[0, 1, 3][..], "is not a particle"),
        ] {
            let mut p = three();
            let e = p.permute(order).unwrap_err();
            assert!(e.contains(says), "{order:?}: {e}");
            assert_eq!(p.m, [1.0, 2.0, 3.0]);
            assert_eq!(p.id, [0, 1, 2]);
        }
    }
}
