//! The density loop (SPEC.md 1.2): summation density, its h-derivative for the Newton
//! iteration on h, the grad-h term Omega, and the velocity derivatives the switches need
//! (SPEC.md 4.1). Runs with each particle's own h only (gather), inside the h iteration.
use sphdsl_macros::sph_ops;

sph_ops! {
    // the generated code's runtime: this crate's `rt` (`::spmhd::rt` by default)
    crate = crate;
    fields { x: vecd, h: scalar, m: scalar, v: vec3, acc: vec3, B: vec3 }

    /// Summation density and grad-h terms (SPEC.md 1.2), evaluated at particle a's own h.
    loop density {
        /// div v, for the Morris-Monaghan viscosity switch and diagnostics
        effect velocity_divergence;
        /// curl v, for the Cullen-Dehnen switch's limiter and diagnostics
        effect velocity_curl;
        /// D(div v)/Dt for the Cullen-Dehnen switch, from the velocity and acceleration
        /// gradients exact to linear order (Phantom's `calculate_divcurlv_from_sums`)
        effect cullen_dehnen requires velocity_divergence, velocity_curl;
        /// grad B of this evaluation's field, for the Tricco & Price (2013) resistivity switch
        effect field_gradient;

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
        /// (\nabla B)_a = -\frac{1}{\Omega_a\rho_a}\sum_b m_b (B_a - B_b)\otimes\nabla_a W_{ab}(h_a), B = \rho(h)(B/\rho) with each particle's h at this evaluation
        op grad_b if field_gradient {
            out grad_b: tensor;
            sum grad_b += m[b] * outer(B[a] - B[b], gradW(h[a]));
            post grad_b = -grad_b / (omega * rho);
        }
        /// R_a = -\sum_b m_b (x_a - x_b)\otimes\nabla_a W_{ab}(h_a), the matrix of gradients exact to linear order (Price 2012): (\nabla A)_a = -S_A R_a^{-1},\ S_A = \sum_b m_b (A_a - A_b)\otimes\nabla_a W_{ab}(h_a)
        op linear_gradient_matrix if cullen_dehnen {
            out rmatrix: tensor;
            sum rmatrix -= m[b] * outer(dx, gradW(h[a]));
        }
        /// \frac{D(\nabla\cdot v)_a}{Dt} = \nabla\cdot a_a - \mathrm{tr}[(\nabla v)_a^2] with the exact-linear gradients of v and of the acceleration a of the last force evaluation (Cullen \& Dehnen 2010)
        op div_v_rate if cullen_dehnen {
            out ddivv_dt: scalar;
            out dv_sum: tensor;
            out da_sum: tensor;
            sum dv_sum += m[b] * outer(v[a] - v[b], gradW(h[a]));
            sum da_sum += m[b] * outer(acc[a] - acc[b], gradW(h[a]));
            let rinv = inv(rmatrix);
            let gv = dv_sum * rinv;
            post ddivv_dt = -trace(da_sum * rinv) - trace(gv * gv);
        }
    }
}
