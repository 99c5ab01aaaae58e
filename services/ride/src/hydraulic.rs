//! One hydraulic post of the four-post rig (eq. 3.35–3.51, docs/models.md §7): the
//! Integral Hydraulik ZXH63/28-250 differential cylinder on a servo valve, in a position
//! loop with a PI controller whose valve command is saturated to ±1 V.
//!
//! State `[x_p, ẋ_p, p_A, p_B, x_v, ẋ_v]`: piston position from mid-stroke (m, up),
//! velocity, the pressures of the piston-side chamber A and the rod-side chamber B (Pa),
//! the normalised spool position (−1 … 1) and its rate.
//!
//! ```text
//! spool     ẍ_v = ω_v²·(k_v·u − x_v − f_hs·sgn(ẋ_v)) − 2·D_v·ω_v·ẋ_v          (3.35, 3.41–3.42)
//! piston    m_t·ẍ_p = A_p·(p_A − α·p_B) − F_f(ẋ_p) − F_e                       (3.36, 3.38)
//! chamber A ṗ_A = E(p_A)/V_A(x_p)·(Q_A − A_p·ẋ_p − Q_L)                         (3.39)
//! chamber B ṗ_B = E(p_B)/V_B(x_p)·(Q_B + α·A_p·ẋ_p + Q_L)                       (3.40)
//! bulk      E(p) = a1·E_max·log10(a2·p/p_max + a3)                              (3.43–3.44)
//! volumes   V_A = V_LA + (s/2 + x_p)·A_p,  V_B = V_LB + (s/2 − x_p)·α·A_p       (3.45–3.46)
//! orifices  Q_A = c_v1·sg(x_v)·√(P0 − p_A) − c_v2·sg(−x_v)·√(p_A − P_T)          (3.47)
//!           Q_B = c_v3·sg(−x_v)·√(P0 − p_B) − c_v4·sg(x_v)·√(p_B − P_T)          (3.48)
//! ```
//!
//! with `sg(x) = max(x, 0)`, signed roots `√(Δp) := sign(Δp)·√|Δp|` regularised below
//! [`PostActuatorParams::root_regularisation_pa`] (the print's smooth approximations
//! 3.49–3.51 serve the same purpose: a finite slope at Δp = 0), a smooth sign
//! `2/π·atan(v/v_ε)` for the hysteresis and the Coulomb friction, and leakage
//! `Q_L = c_L·(p_A − p_B)`.
//!
//! The dissertation prints the structure and the cylinder's data, not the valve, bulk
//! modulus, friction or controller coefficients. Ours ([`PostActuatorParams::default`])
//! are chosen so that the closed loop reproduces what it measured: a small-signal
//! bandwidth of about 1 Hz, and for manoeuvre amplitudes less than half of the wanted
//! motion with a lag approaching a second. The orifice coefficients are solved from the
//! data sheet's no-load speeds (0.21 m/s extending, 0.26 m/s retracting at 160 bar); the
//! PI gains set the bandwidth (the position loop is nearly an integrator of the valve
//! opening, so `ω_c ≈ k_p·v_max`), and saturation at ±1 V caps the speed, which is what
//! makes large manoeuvres fall short and lag.
//!
//! Integration: RK4 at [`PostActuatorParams::substep_s`] (0.1 ms; the stiffest mode, the
//! oil column, is near 30 Hz and the regularised orifices near 750 s⁻¹), the controller
//! sampled once per call of [`PostActuator::step`].

use crate::GRAVITY_M_S2;

/// The cylinder, valve, oil, friction, load and controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PostActuatorParams {
    /// Piston area A_p (chamber A), m² (data sheet: 3.12e-3).
    pub piston_area_m2: f64,
    /// Annulus area (chamber B), m² (data sheet: 2.5e-3); α = annulus / piston.
    pub annulus_area_m2: f64,
    /// Stroke, m (250 mm).
    pub stroke_m: f64,
    /// Supply pressure P0, Pa (160 bar).
    pub supply_pa: f64,
    /// Tank pressure P_T, Pa.
    pub tank_pa: f64,
    /// Orifice coefficient P → A (extending), m³/(s·√Pa).
    pub c_v1: f64,
    /// A → T (retracting).
    pub c_v2: f64,
    /// P → B (retracting).
    pub c_v3: f64,
    /// B → T (extending).
    pub c_v4: f64,
    /// Leakage A → B, m³/(s·Pa).
    pub leakage_m3_s_pa: f64,
    /// Largest bulk modulus E_max, Pa.
    pub bulk_max_pa: f64,
    /// a1, a2, a3 of E(p) = a1·E_max·log10(a2·p/p_max + a3).
    pub bulk_a: [f64; 3],
    /// Pipe volumes V_LA, V_LB, m³.
    pub pipe_volume_m3: [f64; 2],
    /// Valve natural frequency ω_v, rad/s.
    pub valve_omega_rad_s: f64,
    /// Valve damping D_v.
    pub valve_damping: f64,
    /// Valve gain k_v (normalised opening per volt).
    pub valve_gain_per_v: f64,
    /// Valve hysteresis f_hs (normalised).
    pub valve_hysteresis: f64,
    /// Moving mass m_t: piston, rod, post and the corner of the car it carries, kg.
    pub moving_mass_kg: f64,
    /// Coulomb friction, N.
    pub coulomb_friction_n: f64,
    /// Viscous friction, N·s/m.
    pub viscous_friction_n_s_m: f64,
    /// Proportional gain of the position loop, V/m.
    pub kp_v_per_m: f64,
    /// Integral gain, V/(m·s).
    pub ki_v_per_m_s: f64,
    /// Valve command limit, V (±1 V).
    pub command_limit_v: f64,
    /// The data sheet's no-load piston speeds with the valve fully open, m/s: pushing
    /// (extending) and pulling (retracting). The orifices are solved from them.
    pub no_load_speed_m_s: [f64; 2],
    /// Velocity feed-forward (0: off, the dissertation's loop; 1: the model's inverse):
    /// the valve opening that gives the wanted velocity with no load,
    /// `u_ff = gain·ẋ_wanted / v_max` (v_max of the direction), added to the PI command
    /// before the ±1 V limit. ẋ_wanted is the difference of the wanted positions.
    pub velocity_feedforward_gain: f64,
    /// Below this pressure difference the orifice root is linear, Pa.
    pub root_regularisation_pa: f64,
    /// The speed scale of the smooth signs, m/s (normalised/s for the spool).
    pub sign_scale: f64,
    /// The integration sub-step, s.
    pub substep_s: f64,
}

/// The orifice coefficient that gives `speed_m_s` with no load and the valve fully open:
/// flow in through one orifice, out through the other, forces balanced.
fn orifice_for_speed(
    inflow_area_m2: f64,
    outflow_area_m2: f64,
    speed_m_s: f64,
    supply_pa: f64,
) -> f64 {
    // p_in·A_in = p_out·A_out; P0 − p_in = (A_in·v/c)²; p_out = (A_out·v/c)².
    // ⇒ P0 = (v/c)²·(A_in² + A_out³/A_in).
    speed_m_s * (inflow_area_m2 * inflow_area_m2 + outflow_area_m2.powi(3) / inflow_area_m2).sqrt()
        / supply_pa.sqrt()
}

impl Default for PostActuatorParams {
    fn default() -> Self {
        let (piston, annulus, supply) = (3.12e-3, 2.5e-3, 160e5);
        let no_load_speed_m_s = [0.21, 0.26];
        let extend = orifice_for_speed(piston, annulus, no_load_speed_m_s[0], supply);
        let retract = orifice_for_speed(annulus, piston, no_load_speed_m_s[1], supply);
        Self {
            piston_area_m2: piston,
            annulus_area_m2: annulus,
            stroke_m: 0.25,
            supply_pa: supply,
            tank_pa: 0.0,
            c_v1: extend,
            c_v2: retract,
            c_v3: retract,
            c_v4: extend,
            leakage_m3_s_pa: 1e-13,
            bulk_max_pa: 1.4e9,
            bulk_a: [0.5, 90.0, 10.0],
            pipe_volume_m3: [2e-4, 2e-4],
            valve_omega_rad_s: 2.0 * std::f64::consts::PI * 40.0,
            valve_damping: 0.7,
            valve_gain_per_v: 1.0,
            valve_hysteresis: 0.01,
            // 9.9 kg cylinder, ~20 kg post and plate, the front corner of the 1300 kg car
            // with its wheel (≈ 340 kg).
            moving_mass_kg: 370.0,
            coulomb_friction_n: 150.0,
            viscous_friction_n_s_m: 2000.0,
            kp_v_per_m: 24.0,
            ki_v_per_m_s: 6.0,
            command_limit_v: 1.0,
            no_load_speed_m_s,
            velocity_feedforward_gain: 0.0,
            root_regularisation_pa: 1e5,
            sign_scale: 1e-3,
            substep_s: 1e-4,
        }
    }
}

impl PostActuatorParams {
    fn alpha(&self) -> f64 {
        self.annulus_area_m2 / self.piston_area_m2
    }

    fn bulk_pa(&self, pressure_pa: f64) -> f64 {
        let [a1, a2, a3] = self.bulk_a;
        a1 * self.bulk_max_pa * (a2 * pressure_pa.max(0.0) / self.supply_pa + a3).log10()
    }
}

fn smooth_sign(value: f64, scale: f64) -> f64 {
    std::f64::consts::FRAC_2_PI * (value / scale).atan()
}

/// One post in its position loop.
#[derive(Debug, Clone, PartialEq)]
pub struct PostActuator {
    params: PostActuatorParams,
    state: [f64; 6],
    integral_v: f64,
    command_v: f64,
    load_n: f64,
    saturated_steps: u64,
    last_wanted_m: Option<f64>,
}

impl PostActuator {
    /// At mid-stroke, at rest, carrying `load_n` (N, down; e.g. the corner's weight), with
    /// the chamber pressures that hold it.
    pub fn new(params: PostActuatorParams, load_n: f64) -> Self {
        // Hold: p_A·A_p − p_B·A_B = load, with p_B at half the supply.
        let p_b = 0.5 * params.supply_pa;
        let p_a = (load_n + p_b * params.annulus_area_m2) / params.piston_area_m2;
        Self {
            params,
            state: [0.0, 0.0, p_a, p_b, 0.0, 0.0],
            integral_v: 0.0,
            command_v: 0.0,
            load_n,
            saturated_steps: 0,
            last_wanted_m: None,
        }
    }

    /// The post carrying the corner mass `mass_kg` at rest (its weight as the load).
    pub fn carrying(params: PostActuatorParams, mass_kg: f64) -> Self {
        Self::new(params, mass_kg * GRAVITY_M_S2)
    }

    /// The piston position from mid-stroke, m (up).
    pub fn position_m(&self) -> f64 {
        self.state[0]
    }

    /// Its velocity, m/s.
    pub fn velocity_m_s(&self) -> f64 {
        self.state[1]
    }

    /// The chamber pressures p_A, p_B, Pa.
    pub fn pressures_pa(&self) -> [f64; 2] {
        [self.state[2], self.state[3]]
    }

    /// The valve command of the last step, V.
    pub fn command_v(&self) -> f64 {
        self.command_v
    }

    /// Controller steps whose command hit the ±1 V limit.
    pub fn saturated_steps(&self) -> u64 {
        self.saturated_steps
    }

    /// Set the external load, N (down).
    pub fn set_load_n(&mut self, load_n: f64) {
        self.load_n = load_n;
    }

    fn derivative(&self, x: &[f64; 6], command_v: f64) -> [f64; 6] {
        let p = &self.params;
        let alpha = p.alpha();
        let half = 0.5 * p.stroke_m;
        let root = |dp: f64| dp / (dp.abs() + p.root_regularisation_pa).sqrt();
        let (spool, spool_rate) = (x[4], x[5]);
        let open_a = spool.max(0.0);
        let open_b = (-spool).max(0.0);
        let q_a =
            p.c_v1 * open_a * root(p.supply_pa - x[2]) - p.c_v2 * open_b * root(x[2] - p.tank_pa);
        let q_b =
            p.c_v3 * open_b * root(p.supply_pa - x[3]) - p.c_v4 * open_a * root(x[3] - p.tank_pa);
        let q_leak = p.leakage_m3_s_pa * (x[2] - x[3]);
        let volume_a = p.pipe_volume_m3[0] + (half + x[0]).max(0.0) * p.piston_area_m2;
        let volume_b = p.pipe_volume_m3[1] + (half - x[0]).max(0.0) * p.annulus_area_m2;
        let friction = p.coulomb_friction_n * smooth_sign(x[1], p.sign_scale)
            + p.viscous_friction_n_s_m * x[1];
        let force = p.piston_area_m2 * (x[2] - alpha * x[3]) - friction - self.load_n;
        [
            x[1],
            force / p.moving_mass_kg,
            p.bulk_pa(x[2]) / volume_a * (q_a - p.piston_area_m2 * x[1] - q_leak),
            p.bulk_pa(x[3]) / volume_b * (q_b + alpha * p.piston_area_m2 * x[1] + q_leak),
            spool_rate,
            p.valve_omega_rad_s
                * p.valve_omega_rad_s
                * (p.valve_gain_per_v * command_v
                    - spool
                    - p.valve_hysteresis * smooth_sign(spool_rate, p.sign_scale))
                - 2.0 * p.valve_damping * p.valve_omega_rad_s * spool_rate,
        ]
    }

    fn rk4(&mut self, command_v: f64, h: f64) {
        let x0 = self.state;
        let add = |x: &[f64; 6], k: &[f64; 6], s: f64| -> [f64; 6] {
            std::array::from_fn(|i| x[i] + s * k[i])
        };
        let k1 = self.derivative(&x0, command_v);
        let k2 = self.derivative(&add(&x0, &k1, 0.5 * h), command_v);
        let k3 = self.derivative(&add(&x0, &k2, 0.5 * h), command_v);
        let k4 = self.derivative(&add(&x0, &k3, h), command_v);
        for i in 0..6 {
            self.state[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        // The piston stops at its ends; the pressures stay physical.
        let half = 0.5 * self.params.stroke_m;
        if self.state[0].abs() > half {
            self.state[0] = self.state[0].clamp(-half, half);
            self.state[1] = 0.0;
        }
        self.state[2] = self.state[2].clamp(self.params.tank_pa, 2.0 * self.params.supply_pa);
        self.state[3] = self.state[3].clamp(self.params.tank_pa, 2.0 * self.params.supply_pa);
    }

    /// One controller period of `dt_s` towards the wanted position `wanted_m` (from
    /// mid-stroke, up): the PI command plus the velocity feed-forward (saturated, the
    /// integral held while saturated), then the plant over the period in sub-steps.
    pub fn step(&mut self, wanted_m: f64, dt_s: f64) {
        let p = self.params;
        let error_m = wanted_m - self.state[0];
        let wanted_velocity = self
            .last_wanted_m
            .map_or(0.0, |last| (wanted_m - last) / dt_s);
        self.last_wanted_m = Some(wanted_m);
        let v_max = if wanted_velocity >= 0.0 {
            p.no_load_speed_m_s[0]
        } else {
            p.no_load_speed_m_s[1]
        };
        let feedforward_v =
            p.velocity_feedforward_gain * wanted_velocity / v_max / p.valve_gain_per_v;
        let unlimited = p.kp_v_per_m * error_m
            + self.integral_v
            + p.ki_v_per_m_s * error_m * dt_s
            + feedforward_v;
        let command = unlimited.clamp(-p.command_limit_v, p.command_limit_v);
        if command == unlimited {
            self.integral_v += p.ki_v_per_m_s * error_m * dt_s;
        } else {
            self.saturated_steps += 1;
        }
        self.command_v = command;
        let substeps = (dt_s / p.substep_s).ceil().max(1.0) as usize;
        let h = dt_s / substeps as f64;
        for _ in 0..substeps {
            self.rk4(command, h);
        }
    }
}

/// Gain and phase of `output` against `input` at `frequency_hz`, sampled every `dt_s`,
/// over whole periods: the fundamental of each by correlation with sin and cos.
/// Returns (gain, phase in rad, negative when the output lags).
pub fn gain_and_phase(input: &[f64], output: &[f64], frequency_hz: f64, dt_s: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    let fundamental = |signal: &[f64]| {
        let (mut s, mut c) = (0.0, 0.0);
        for (k, v) in signal.iter().enumerate() {
            let (sin, cos) = (w * k as f64 * dt_s).sin_cos();
            s += v * sin;
            c += v * cos;
        }
        (s, c)
    };
    let (si, ci) = fundamental(input);
    let (so, co) = fundamental(output);
    let gain = (so * so + co * co).sqrt() / (si * si + ci * ci).sqrt();
    let mut phase = co.atan2(so) - ci.atan2(si);
    while phase > std::f64::consts::PI {
        phase -= 2.0 * std::f64::consts::PI;
    }
    while phase < -std::f64::consts::PI {
        phase += 2.0 * std::f64::consts::PI;
    }
    (gain, phase)
}

/// The closed loop's response to a wanted sine of `amplitude_m` at `frequency_hz`: 3
/// periods to settle, then 4 measured, at the 1 ms controller period. (gain, phase rad).
pub fn sine_response(
    params: PostActuatorParams,
    load_n: f64,
    amplitude_m: f64,
    frequency_hz: f64,
) -> (f64, f64) {
    let dt_s = 1e-3;
    let period_steps = (1.0 / (frequency_hz * dt_s)).round() as usize;
    let mut post = PostActuator::new(params, load_n);
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    let (mut input, mut output) = (Vec::new(), Vec::new());
    for k in 0..7 * period_steps {
        let wanted = amplitude_m * (w * k as f64 * dt_s).sin();
        post.step(wanted, dt_s);
        if k >= 3 * period_steps {
            input.push(wanted);
            output.push(post.position_m());
        }
    }
    // Sampled from the 3rd period on: the same phase origin for both signals.
    gain_and_phase(&input, &output, frequency_hz, dt_s)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests;
