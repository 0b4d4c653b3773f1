//! The force loop (SPEC.md 2-4): every neighbour term of the momentum, induction, energy and
//! cleaning equations, fused into one traversal with both kernel gradients per pair.
//! Sign convention: grad_a W_ab(h) = -rhat F_ab(h), F >= 0 (SPEC.md 1.2).
use sphdsl_macros::sph_ops;

sph_ops! {
    // the generated code's runtime: this crate's `rt` (`::spmhd::rt` by default)
    crate = crate;
    fields {
        x: vecd, h: scalar, m: scalar, v: vec3, B: vec3, rho: scalar, omega: scalar,
        P: scalar, vwave: scalar, u: scalar, psi: scalar, alpha: scalar, alpha_b: scalar,
        f_borve: scalar
    }
    params { beta_av, alpha_u }

    /// The SPMHD force loop: momentum, induction (evolving B/rho), thermal energy, the
    /// difference div B that drives the cleaning, and the timestep signal speed.
    loop force {
        /// ideal MHD: magnetic stress and induction
        effect mhd;
        /// Borve et al. B(div B) subtraction with the symmetric div B
        effect borve requires mhd;
        /// hyperbolic cleaning: grad psi in the induction equation
        effect cleaning requires mhd;
        /// the div B that drives psi and the grad psi of the induction equation:
        /// `difference` div B with the symmetric grad psi (conjugate; the default),
        /// `symmetric` div B with the difference grad psi (conjugate), or `non_conjugate`:
        /// difference div B with the difference grad psi (Price & Monaghan 2005)
        effect div_b: difference | symmetric | non_conjugate requires cleaning;
        /// artificial viscosity (Monaghan 1997 signal-velocity form, Phantom's pairing)
        effect viscosity;
        /// artificial resistivity (Price & Monaghan 2005 form)
        effect resistivity requires mhd;
        /// its signal speed v_sig,B: `phantom`, |v_ab x rhat| (the default); `ndspmhd`,
        /// |v_a - v_b|; `tp13`, (v*_a + v*_b)/2 + |v_ab . rhat| with v* the fast speed along
        /// rhat (ndspmhd with the TP13 switch); `wave`, (v_wave,a + v_wave,b)/2 + |v_ab . rhat|
        effect resistivity_speed: phantom | ndspmhd | tp13 | wave requires resistivity;
        /// evolve the thermal energy (adiabatic EOS)
        effect energy;
        /// artificial thermal conductivity
        effect conductivity requires energy;
        /// the grad B tensor (for the Tricco & Price 2013 resistivity switch) and curl B
        effect field_gradients requires mhd;

        /// the resistivity's pair factor: \tfrac12\bar\alpha_B K_{ab}, times v_{sig,B} in each form
        let resistive_rate = 0.25 * (alpha_b[a] + alpha_b[b]) * m[b] * (F(h[a]) / (omega[a] * rho[a]^2) + F(h[b]) / (omega[b] * rho[b]^2));
        /// the fast magnetosonic speed along rhat: v^{*2} = \tfrac12[v_w^2 + \sqrt{v_w^4 - 4c^2(B\cdot\hat r)^2/\rho}], c^2 = v_w^2 - B^2/\rho
        let vfast(s) = sqrt(0.5 * (vwave[s]^2 + sqrt(max(vwave[s]^4 - 4 * (vwave[s]^2 - norm2(B[s]) / rho[s]) * dot(B[s], rhat)^2 / rho[s], 0))));
        /// the resistivity's signal speeds, one per value of `resistivity_speed`
        let vsigb_phantom = norm(cross(v[a] - v[b], rhat));
        let vsigb_ndspmhd = norm(v[a] - v[b]);
        let vsigb_tp13 = 0.5 * (vfast(a) + vfast(b)) + abs(dot(v[a] - v[b], rhat));
        let vsigb_wave = 0.5 * (vwave[a] + vwave[b]) + abs(dot(v[a] - v[b], rhat));

        /// \frac{dv_a}{dt} = -\sum_b m_b\left[\frac{P_a}{\Omega_a\rho_a^2}\nabla_a W_{ab}(h_a) + \frac{P_b}{\Omega_b\rho_b^2}\nabla_a W_{ab}(h_b)\right]
        op pressure_force {
            out dvdt: vec3;
            let p(s) = P[s] / (omega[s] * rho[s]^2);
            sum dvdt -= m[b] * (p(a) * gradW(h[a]) + p(b) * gradW(h[b]));
        }
        /// \frac{dv_a}{dt} \mathrel{+}= \sum_b m_b\left[\frac{M_a}{\Omega_a\rho_a^2}\nabla_a W_{ab}(h_a) + \frac{M_b}{\Omega_b\rho_b^2}\nabla_a W_{ab}(h_b)\right],\ M = BB^T - \tfrac12 B^2 I
        op magnetic_stress if mhd {
            let stress(s) = (outer(B[s], B[s]) - 0.5 * dot(B[s], B[s]) * I) / (omega[s] * rho[s]^2);
            sum dvdt += m[b] * (stress(a) * gradW(h[a]) + stress(b) * gradW(h[b]));
        }
        /// (\nabla\cdot B)^{sym}_a = \rho_a\sum_b m_b\left[\frac{B_a\cdot\nabla_a W_{ab}(h_a)}{\Omega_a\rho_a^2} + \frac{B_b\cdot\nabla_a W_{ab}(h_b)}{\Omega_b\rho_b^2}\right]
        op div_b_symmetric if borve || div_b == symmetric {
            out div_b_sym: scalar;
            let bw(s) = dot(B[s], gradW(h[s])) / (omega[s] * rho[s]^2);
            sum div_b_sym += m[b] * (bw(a) + bw(b));
            post div_b_sym = rho[a] * div_b_sym;
        }
        /// \frac{dv_a}{dt} \mathrel{-}= f_a B_a (\nabla\cdot B)^{sym}_a/\rho_a \quad (Borve, Omang \& Trulsen 2001)
        op borve_correction if borve {
            post dvdt -= f_borve[a] * B[a] * div_b_sym / rho[a];
        }
        /// \frac{d(B/\rho)_a}{dt} = -\frac{1}{\Omega_a\rho_a^2}\sum_b m_b (v_a - v_b)\,[B_a\cdot\nabla_a W_{ab}(h_a)]
        op induction if mhd {
            out dbevol: vec3;
            sum dbevol -= m[b] * (v[a] - v[b]) * dot(B[a], gradW(h[a])) / (omega[a] * rho[a]^2);
        }
        /// \frac{d(B/\rho)_a}{dt} \mathrel{-}= \frac{(\nabla\psi)^{sym}_a}{\rho_a} = \sum_b m_b\left[\frac{\psi_a}{\Omega_a\rho_a^2}\nabla_a W_{ab}(h_a) + \frac{\psi_b}{\Omega_b\rho_b^2}\nabla_a W_{ab}(h_b)\right]
        op grad_psi_symmetric if cleaning && div_b == difference {
            let pw(s) = psi[s] / (omega[s] * rho[s]^2);
            sum dbevol -= m[b] * (pw(a) * gradW(h[a]) + pw(b) * gradW(h[b]));
        }
        /// \frac{d(B/\rho)_a}{dt} \mathrel{-}= \frac{(\nabla\psi)^{diff}_a}{\rho_a} = \frac{1}{\Omega_a\rho_a^2}\sum_b m_b (\psi_b - \psi_a)\nabla_a W_{ab}(h_a)
        op grad_psi_difference if div_b != difference {
            sum dbevol -= m[b] * (psi[b] - psi[a]) * gradW(h[a]) / (omega[a] * rho[a]^2);
        }
        /// (\nabla\cdot B)^{diff}_a = -\frac{1}{\Omega_a\rho_a}\sum_b m_b (B_a - B_b)\cdot\nabla_a W_{ab}(h_a)
        op div_b_difference if mhd {
            out div_b: scalar;
            sum div_b += m[b] * dot(B[a] - B[b], gradW(h[a]));
            post div_b = -div_b / (omega[a] * rho[a]);
        }
        /// (\partial_j B_i)_a = -\frac{1}{\Omega_a\rho_a}\sum_b m_b (B_a - B_b)_i\,\partial_j W_{ab}(h_a)
        op grad_b_tensor if field_gradients {
            out grad_b: tensor;
            sum grad_b += m[b] * outer(B[a] - B[b], gradW(h[a]));
            post grad_b = -grad_b / (omega[a] * rho[a]);
        }
        /// (\nabla\times B)_a = \frac{1}{\Omega_a\rho_a}\sum_b m_b (B_a - B_b)\times\nabla_a W_{ab}(h_a)
        op curl_b_difference if field_gradients {
            out curl_b: vec3;
            sum curl_b += m[b] * cross(B[a] - B[b], gradW(h[a]));
            post curl_b = curl_b / (omega[a] * rho[a]);
        }
        /// \frac{d\rho_a}{dt} = \frac{1}{\Omega_a}\sum_b m_b (v_a - v_b)\cdot\nabla_a W_{ab}(h_a), \quad (\nabla\cdot v)_a = -\frac{1}{\rho_a}\frac{d\rho_a}{dt}
        op continuity {
            out drhodt: scalar;
            sum drhodt += m[b] * dot(v[a] - v[b], gradW(h[a]));
            post drhodt = drhodt / omega[a];
        }
        /// \frac{du_a}{dt} = \frac{P_a}{\rho_a^2}\frac{d\rho_a}{dt}
        op pdv_work if energy {
            out dudt: scalar;
            post dudt = dudt + P[a] / rho[a]^2 * drhodt;
        }
        /// q_s = -\tfrac12\rho_s v_{sig,s}(v_{ab}\cdot\hat r),\ v_{sig,s} = \max(\alpha_s v_{wave,s} - \beta\, v_{ab}\cdot\hat r, 0) for approaching pairs; \frac{du_a}{dt} \mathrel{+}= \tfrac12\sum_b m_b \frac{v_{sig,a}}{\rho_a}(v_{ab}\cdot\hat r)^2\frac{F_{ab}(h_a)}{\Omega_a}
        op artificial_viscosity if viscosity {
            let vr = dot(v[a] - v[b], rhat);
            let vsig(s) = max(alpha[s] * vwave[s] - beta_av * vr, 0);
            let q(s) = if vr < 0 { -0.5 * vsig(s) * vr / (omega[s] * rho[s]) } else { 0 };
            sum dvdt -= m[b] * (q(a) * gradW(h[a]) + q(b) * gradW(h[b]));
        }
        /// viscous heating of particle a (approaching pairs only)
        op viscous_heating if viscosity && energy {
            let vr = dot(v[a] - v[b], rhat);
            let vsig_a = max(alpha[a] * vwave[a] - beta_av * vr, 0);
            sum dudt += if vr < 0 { 0.5 * m[b] * vsig_a / rho[a] * vr^2 * F(h[a]) / omega[a] } else { 0 };
        }
        /// \frac{d(B/\rho)_a}{dt} \mathrel{-}= \sum_b \tfrac12\bar\alpha_B v_{sig,B} K_{ab}(B_a - B_b),\ K_{ab} = \frac{m_b F_{ab}(h_a)}{\Omega_a\rho_a^2} + \frac{m_b F_{ab}(h_b)}{\Omega_b\rho_b^2},\ v_{sig,B} = |v_{ab}\times\hat r| (Phantom)
        op artificial_resistivity if resistivity && resistivity_speed == phantom {
            sum dbevol -= resistive_rate * vsigb_phantom * (B[a] - B[b]);
        }
        /// the same with ndspmhd's v_{sig,B} = |v_a - v_b|
        op artificial_resistivity_ndspmhd if resistivity_speed == ndspmhd {
            sum dbevol -= resistive_rate * vsigb_ndspmhd * (B[a] - B[b]);
        }
        /// the same with v_{sig,B} = \tfrac12(v^*_a + v^*_b) + |v_{ab}\cdot\hat r|, v^* the fast speed along \hat r (ndspmhd's TP13 branch)
        op artificial_resistivity_tp13 if resistivity_speed == tp13 {
            sum dbevol -= resistive_rate * vsigb_tp13 * (B[a] - B[b]);
        }
        /// the same with v_{sig,B} = \tfrac12(v_{wave,a} + v_{wave,b}) + |v_{ab}\cdot\hat r|
        op artificial_resistivity_wave if resistivity_speed == wave {
            sum dbevol -= resistive_rate * vsigb_wave * (B[a] - B[b]);
        }
        /// \frac{du_a}{dt} \mathrel{+}= \sum_b \tfrac14\bar\alpha_B v_{sig,B} K_{ab}|B_a - B_b|^2 (the magnetic energy the resistivity removes)
        op resistive_heating if resistivity && energy && resistivity_speed == phantom {
            sum dudt += 0.5 * resistive_rate * vsigb_phantom * norm2(B[a] - B[b]);
        }
        /// resistive heating with ndspmhd's signal speed
        op resistive_heating_ndspmhd if resistivity_speed == ndspmhd && energy {
            sum dudt += 0.5 * resistive_rate * vsigb_ndspmhd * norm2(B[a] - B[b]);
        }
        /// resistive heating with the TP13 signal speed
        op resistive_heating_tp13 if resistivity_speed == tp13 && energy {
            sum dudt += 0.5 * resistive_rate * vsigb_tp13 * norm2(B[a] - B[b]);
        }
        /// resistive heating with the wave signal speed
        op resistive_heating_wave if resistivity_speed == wave && energy {
            sum dudt += 0.5 * resistive_rate * vsigb_wave * norm2(B[a] - B[b]);
        }
        /// \frac{du_a}{dt} \mathrel{-}= \sum_b \tfrac12\alpha_u v_{sig,u}(u_a - u_b)\left[\frac{m_b F_{ab}(h_a)}{\Omega_a\rho_a} + \frac{m_b F_{ab}(h_b)}{\Omega_b\rho_b}\right],\ v_{sig,u} = \sqrt{|P_a - P_b|/\bar\rho_{ab}}
        op artificial_conductivity if conductivity {
            let vsigu = sqrt(abs(P[a] - P[b]) / (0.5 * (rho[a] + rho[b])));
            sum dudt -= 0.5 * alpha_u * vsigu * (u[a] - u[b]) * m[b] * (F(h[a]) / (omega[a] * rho[a]) + F(h[b]) / (omega[b] * rho[b]));
        }
        /// v_{sig,a} = \max_b \max(v_{wave,a} - \beta v_{ab}\cdot\hat r,\ v_{wave,b} - \beta v_{ab}\cdot\hat r,\ 0) for the Courant condition
        op signal_speed {
            out vsig_max: scalar;
            let vr = dot(v[a] - v[b], rhat);
            max vsig_max = max(vwave[a] - beta_av * vr, vwave[b] - beta_av * vr);
        }
    }
}
