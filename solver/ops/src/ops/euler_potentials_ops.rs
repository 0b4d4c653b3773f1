//! Euler potentials (the alternative to cleaning that the talk compares against):
//! B = grad alpha x grad beta with alpha and beta advected with the flow (constant on each
//! particle), so div B = 0 by construction but some fields cannot be represented.
use sphdsl_macros::sph_ops;

sph_ops! {
    // the generated code's runtime: this crate's `rt` (`::spmhd::rt` by default)
    crate = crate;
    fields { x: vecd, h: scalar, m: scalar, rho: scalar, omega: scalar, alpha_ep: scalar, beta_ep: scalar }

    /// The magnetic field from the Euler potentials, with the difference gradient (own h).
    loop euler_potentials(dims = [2, 3]) {
        /// in 2D: beta = z, so grad beta is the unit vector z exactly
        effect planar;

        /// (\nabla\alpha)_a = -\frac{1}{\Omega_a\rho_a}\sum_b m_b(\alpha_a - \alpha_b)\nabla_a W_{ab}(h_a)
        op grad_alpha {
            out grad_alpha: vecd;
            sum grad_alpha += m[b] * (alpha_ep[a] - alpha_ep[b]) * gradW(h[a]);
            post grad_alpha = -grad_alpha / (omega[a] * rho[a]);
        }
        /// (\nabla\beta)_a, the same operator
        op grad_beta if !planar {
            out grad_beta: vecd;
            sum grad_beta += m[b] * (beta_ep[a] - beta_ep[b]) * gradW(h[a]);
            post grad_beta = -grad_beta / (omega[a] * rho[a]);
        }
        /// B_a = (\nabla\alpha)_a\times(\nabla\beta)_a
        op field if !planar {
            out B: vec3;
            post B = cross(grad_alpha, grad_beta);
        }
        /// B_a = (\nabla\alpha)_a\times\hat z
        op field_planar if planar {
            out B: vec3;
            post B = cross(grad_alpha, vec3(0, 0, 1));
        }
    }
}
