//! The density loop (SPEC.md 1.2): summation density, its h-derivative for the Newton
//! iteration on h, the grad-h term Omega, and the velocity derivatives the switches need.
//! Runs with each particle's own h only (gather), inside the h iteration.
use sphdsl_macros::sph_ops;

sph_ops! {
    // the generated code's runtime: this crate's `rt` (`::spmhd::rt` by default)
    crate = crate;
    fields { x: vecd, h: scalar, m: scalar, v: vec3 }

    /// Summation density and grad-h terms (SPEC.md 1.2), evaluated at particle a's own h.
    loop density {
        /// div v, for the Morris-Monaghan viscosity switch and diagnostics
        effect velocity_divergence;
        /// curl v, for diagnostics only (no switch reads it)
        effect velocity_curl;

        /// \rho_a = \sum_b m_b W_{ab}(h_a) + m_a W(0, h_a)
        op density {
            out rho: scalar;
            sum rho += m[b] * W(h[a]);
            post rho = rho + m[a] * W0(h[a]);
        }
        /// \partial\rho_a/\partial h_a = \sum_b m_b \partial W_{ab}(h_a)/\partial h_a (self term included)
        op drho_dh {
            out drhodh: scalar;
            sum drhodh += m[b] * dWdh(h[a]);
            post drhodh = drhodh + m[a] * dWdh0(h[a]);
        }
        /// \Omega_a = 1 - \frac{\partial h_a}{\partial\rho_a}\sum_b m_b \frac{\partial W_{ab}}{\partial h_a}, \quad \frac{\partial h}{\partial\rho} = -\frac{h}{d\rho}
        op omega {
            out omega: scalar;
            post omega = 1 + h[a] * drhodh / (dim * rho);
        }
        /// (\nabla\cdot v)_a = -\frac{1}{\Omega_a\rho_a}\sum_b m_b (v_a - v_b)\cdot\nabla_a W_{ab}(h_a)
        op div_v if velocity_divergence {
            out div_v: scalar;
            sum div_v += m[b] * dot(v[a] - v[b], gradW(h[a]));
            post div_v = -div_v / (omega * rho);
        }
        /// (\nabla\times v)_a = \frac{1}{\Omega_a\rho_a}\sum_b m_b (v_a - v_b)\times\nabla_a W_{ab}(h_a)
        op curl_v if velocity_curl {
            out curl_v: vec3;
            sum curl_v += m[b] * cross(v[a] - v[b], gradW(h[a]));
            post curl_v = curl_v / (omega * rho);
        }
    }
}
