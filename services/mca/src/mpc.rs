//! Model-predictive cueing, first part (issue 15): the optimal tilt of one platform axis over a
//! horizon, with the default vestibular model (Meiry, [`crate::vestibular`]) inside.
//!
//! Per tilt axis (roll against the lateral specific force and the roll rate, pitch against
//! the longitudinal specific force and the pitch rate), small angles, the platform's centre
//! of rotation at the head:
//!
//! ```text
//! state   x = (α, α̇, o₁, o₂, c₁, c₂)      tilt, tilt rate, otolith and canal states
//! input   u = α̈                          tilt acceleration, held over each step
//! vehicle w = (f_v, ω_v)                  the car's specific force and body rate on the axis
//! otolith a₂·ö + a₁·ȯ + o = σ·g·α − f_v,   e_f = k·(τ₁·ȯ + o)     (k(τ₁s+1)/((τ₂s+1)(τ_s s+1)))
//! canal   b₂·c̈ + b₁·ċ + c = α̇ − ω_v,     e_ω = α̇ − ω_v − b₁·ċ − c (τ_Lτ_a s²/((τ_L s+1)(τ_a s+1)))
//! ```
//!
//! with `a₂ = τ₂τ_s`, `a₁ = τ₂ + τ_s`, `b₂ = τ_Lτ_a`, `b₁ = τ_L + τ_a`, σ = +1 for roll
//! (a roll φ is felt as f_y = g·sin φ) and −1 for pitch (f_x = −g·sin θ). Because the models
//! are linear, `e_f` and `e_ω` are the perceived differences between platform and vehicle:
//! the cost penalises exactly what the driver would notice.
//!
//! The model is discretised exactly (zero-order hold, matrix exponential) at `step_s`; over
//! `horizon` steps the predicted states are affine in the inputs (condensed), and the plan
//! minimises
//!
//! ```text
//! J = Σ_{k=1..N} [ w_f·e_f,k² + w_ω·e_ω,k² + q_α·α_k² + q_α̇·α̇_k² ] + Σ_{k=0..N−1} r·u_k²
//! ```
//!
//! subject to `|α_k| ≤ α_max`, `|α̇_k| ≤ α̇_max` (the tilt-rate perception threshold) and
//! `|u_k| ≤ α̈_max`: a dense QP of `horizon` variables, solved by Clarabel (pure Rust interior
//! point). Without active constraints its optimum equals the finite-horizon affine LQ
//! solution of the same problem (backward Riccati recursion, [`TiltMpc::riccati_plan`]), which
//! the tests compare.
//!
//! Not yet here: heave, the strokes through the linearised IK (they couple the axes), the
//! solver thread with interpolation and fallback, the config keys and replay's `--mca mpc`.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::{DMatrix, DVector, RowDVector};
use shared_types::GRAVITY_M_S2;

use crate::vestibular::{
    CANAL_TAU_A_S, MEIRY_TAU_L_PITCH_S, MEIRY_TAU_L_ROLL_S, OTOLITH_GAIN, OTOLITH_TAU_LEAD_S,
    OTOLITH_TAU_LONG_S, OTOLITH_TAU_SHORT_S,
};

/// States of one axis.
pub const STATES: usize = 6;

/// Which tilt axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TiltAxis {
    /// Roll, against the lateral specific force f_y and the roll rate p.
    Roll,
    /// Pitch, against the longitudinal specific force f_x and the pitch rate q.
    Pitch,
}

impl TiltAxis {
    /// σ: the specific force a positive tilt makes, per g.
    fn sign(self) -> f64 {
        match self {
            TiltAxis::Roll => 1.0,
            TiltAxis::Pitch => -1.0,
        }
    }

    fn canal_tau_l_s(self) -> f64 {
        match self {
            TiltAxis::Roll => MEIRY_TAU_L_ROLL_S,
            TiltAxis::Pitch => MEIRY_TAU_L_PITCH_S,
        }
    }
}

/// The weights, limits and horizon of one axis's plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcSettings {
    /// Step of the plan, s.
    pub step_s: f64,
    /// Steps in the horizon.
    pub horizon: usize,
    /// Weight on the perceived specific-force difference, 1/(m/s²)².
    pub weight_specific_force: f64,
    /// Weight on the perceived angular-velocity difference, 1/(rad/s)².
    pub weight_angular_velocity: f64,
    /// Pull of the tilt back to neutral, 1/rad².
    pub weight_tilt: f64,
    /// Weight on the tilt rate, 1/(rad/s)².
    pub weight_tilt_rate: f64,
    /// Effort: weight on the tilt acceleration, 1/(rad/s²)².
    pub weight_acceleration: f64,
    /// Largest tilt, rad.
    pub max_tilt_rad: f64,
    /// Largest tilt rate (the perception threshold), rad/s.
    pub max_tilt_rate_rad_s: f64,
    /// Largest tilt acceleration, rad/s².
    pub max_tilt_acceleration_rad_s2: f64,
}

/// Why a plan could not be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MpcError {
    /// A setting is out of range.
    #[error("invalid MPC setting {name} = {value}: {allowed}")]
    Setting {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The reference has the wrong length.
    #[error("the reference has {got} samples; the horizon needs {needed} (horizon + 1)")]
    Reference {
        /// Samples given.
        got: usize,
        /// Samples needed.
        needed: usize,
    },
    /// The solver did not reach a solution.
    #[error("the QP solver stopped without a solution: {0}")]
    Solver(String),
}

/// One axis's discrete model and its condensed prediction.
#[derive(Debug, Clone)]
pub struct TiltMpc {
    settings: MpcSettings,
    a: DMatrix<f64>,
    b: DVector<f64>,
    e: DMatrix<f64>,
    /// Error outputs (e_f, e_ω) = C·x + D·w.
    c: DMatrix<f64>,
    d: DMatrix<f64>,
    /// Stage weight on x: Cᵀ·W·C + diag(q_α, q_α̇, 0…).
    m: DMatrix<f64>,
    /// Cross weight Cᵀ·W·D.
    n: DMatrix<f64>,
    weights: DMatrix<f64>,
    /// Stacked prediction of x₁…x_N: Φ·x₀ + Γ·U + Λ·(w₀…w_{N−1}).
    phi: DMatrix<f64>,
    gamma: DMatrix<f64>,
    lambda: DMatrix<f64>,
    hessian: DMatrix<f64>,
    solver: CachedSolver,
}

/// The QP solver, set up once per planner; a clone starts without one (it is set up again
/// on its first plan).
#[derive(Default)]
struct CachedSolver(Option<Box<DefaultSolver<f64>>>);

impl Clone for CachedSolver {
    fn clone(&self) -> Self {
        Self(None)
    }
}

impl std::fmt::Debug for CachedSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "CachedSolver(set up)"
        } else {
            "CachedSolver(none)"
        })
    }
}

/// A plan: the tilt accelerations and the predicted states x₁…x_N.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// u₀…u_{N−1}, rad/s².
    pub acceleration_rad_s2: Vec<f64>,
    /// x₁…x_N.
    pub states: Vec<[f64; STATES]>,
}

fn check(name: &'static str, value: f64, ok: bool, allowed: &'static str) -> Result<(), MpcError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(MpcError::Setting {
            name,
            value,
            allowed,
        })
    }
}

impl TiltMpc {
    /// The model of `axis` discretised at `settings.step_s`, and the condensed prediction
    /// over `settings.horizon` steps.
    pub fn new(axis: TiltAxis, settings: MpcSettings) -> Result<Self, MpcError> {
        let s = settings;
        check(
            "step_s",
            s.step_s,
            s.step_s > 0.0 && s.step_s <= 1.0,
            "0 < step ≤ 1 s",
        )?;
        check(
            "horizon",
            s.horizon as f64,
            (1..=500).contains(&s.horizon),
            "1 … 500 steps",
        )?;
        for (name, value) in [
            ("weight_specific_force", s.weight_specific_force),
            ("weight_angular_velocity", s.weight_angular_velocity),
            ("weight_tilt", s.weight_tilt),
            ("weight_tilt_rate", s.weight_tilt_rate),
        ] {
            check(name, value, value >= 0.0, "≥ 0")?;
        }
        check(
            "weight_acceleration",
            s.weight_acceleration,
            s.weight_acceleration > 0.0,
            "> 0 (the QP must be strictly convex)",
        )?;
        for (name, value) in [
            ("max_tilt_rad", s.max_tilt_rad),
            ("max_tilt_rate_rad_s", s.max_tilt_rate_rad_s),
            (
                "max_tilt_acceleration_rad_s2",
                s.max_tilt_acceleration_rad_s2,
            ),
        ] {
            check(name, value, value > 0.0, "> 0")?;
        }

        // Continuous model.
        let (k, tau_1, a2, a1) = (
            OTOLITH_GAIN,
            OTOLITH_TAU_LEAD_S,
            OTOLITH_TAU_LONG_S * OTOLITH_TAU_SHORT_S,
            OTOLITH_TAU_LONG_S + OTOLITH_TAU_SHORT_S,
        );
        let tau_l = axis.canal_tau_l_s();
        let (b2, b1) = (tau_l * CANAL_TAU_A_S, tau_l + CANAL_TAU_A_S);
        let sigma_g = axis.sign() * GRAVITY_M_S2;
        let mut ac = DMatrix::<f64>::zeros(STATES, STATES);
        let mut bc = DVector::<f64>::zeros(STATES);
        let mut ec = DMatrix::<f64>::zeros(STATES, 2);
        ac[(0, 1)] = 1.0;
        bc[1] = 1.0;
        ac[(2, 3)] = 1.0;
        ac[(3, 0)] = sigma_g / a2;
        ac[(3, 2)] = -1.0 / a2;
        ac[(3, 3)] = -a1 / a2;
        ec[(3, 0)] = -1.0 / a2;
        ac[(4, 5)] = 1.0;
        ac[(5, 1)] = 1.0 / b2;
        ac[(5, 4)] = -1.0 / b2;
        ac[(5, 5)] = -b1 / b2;
        ec[(5, 1)] = -1.0 / b2;
        let mut c = DMatrix::<f64>::zeros(2, STATES);
        let mut d = DMatrix::<f64>::zeros(2, 2);
        c[(0, 2)] = k;
        c[(0, 3)] = k * tau_1;
        c[(1, 1)] = 1.0;
        c[(1, 4)] = -1.0;
        c[(1, 5)] = -b1;
        d[(1, 1)] = -1.0;

        // Zero-order hold of u and w: exp([[A, B, E], [0, 0, 0]]·h).
        let n_in = 3;
        let mut big = DMatrix::<f64>::zeros(STATES + n_in, STATES + n_in);
        big.view_mut((0, 0), (STATES, STATES)).copy_from(&ac);
        big.view_mut((0, STATES), (STATES, 1)).copy_from(&bc);
        big.view_mut((0, STATES + 1), (STATES, 2)).copy_from(&ec);
        let discrete = (big * s.step_s).exp();
        let a = discrete.view((0, 0), (STATES, STATES)).into_owned();
        let b = discrete
            .view((0, STATES), (STATES, 1))
            .column(0)
            .into_owned();
        let e = discrete.view((0, STATES + 1), (STATES, 2)).into_owned();

        let weights = DMatrix::from_diagonal(&DVector::from_vec(vec![
            s.weight_specific_force,
            s.weight_angular_velocity,
        ]));
        let mut m = c.transpose() * &weights * &c;
        m[(0, 0)] += s.weight_tilt;
        m[(1, 1)] += s.weight_tilt_rate;
        let n = c.transpose() * &weights * &d;

        // Condensed prediction.
        let horizon = s.horizon;
        let mut phi = DMatrix::<f64>::zeros(STATES * horizon, STATES);
        let mut gamma = DMatrix::<f64>::zeros(STATES * horizon, horizon);
        let mut lambda = DMatrix::<f64>::zeros(STATES * horizon, 2 * horizon);
        let mut power = DMatrix::<f64>::identity(STATES, STATES);
        // powers[j] = A^j
        let mut powers = Vec::with_capacity(horizon);
        for _ in 0..horizon {
            powers.push(power.clone());
            power = &a * &power;
        }
        for row in 0..horizon {
            // x_{row+1} = A^{row+1} x0 + Σ_{j=0..row} A^{row−j} (B u_j + E w_j)
            phi.view_mut((STATES * row, 0), (STATES, STATES))
                .copy_from(&(&a * &powers[row]));
            for j in 0..=row {
                let p = &powers[row - j];
                gamma
                    .view_mut((STATES * row, j), (STATES, 1))
                    .copy_from(&(p * &b));
                lambda
                    .view_mut((STATES * row, 2 * j), (STATES, 2))
                    .copy_from(&(p * &e));
            }
        }
        let mut m_bar = DMatrix::<f64>::zeros(STATES * horizon, STATES * horizon);
        for row in 0..horizon {
            m_bar
                .view_mut((STATES * row, STATES * row), (STATES, STATES))
                .copy_from(&m);
        }
        let mut hessian = gamma.transpose() * &m_bar * &gamma;
        for i in 0..horizon {
            hessian[(i, i)] += s.weight_acceleration;
        }
        hessian *= 2.0;
        Ok(Self {
            settings,
            a,
            b,
            e,
            c,
            d,
            m,
            n,
            weights,
            phi,
            gamma,
            lambda,
            hessian,
            solver: CachedSolver::default(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// The discrete model (A, B, E) at the plan's step.
    pub fn model(&self) -> (&DMatrix<f64>, &DVector<f64>, &DMatrix<f64>) {
        (&self.a, &self.b, &self.e)
    }

    /// The perceived differences (e_f, e_ω) of state `x` with the vehicle at `w`.
    pub fn perceived_error(&self, x: &[f64; STATES], w: [f64; 2]) -> [f64; 2] {
        let out =
            &self.c * DVector::from_column_slice(x) + &self.d * DVector::from_column_slice(&w);
        [out[0], out[1]]
    }

    fn check_reference(&self, reference: &[[f64; 2]]) -> Result<(), MpcError> {
        let needed = self.settings.horizon + 1;
        if reference.len() != needed {
            return Err(MpcError::Reference {
                got: reference.len(),
                needed,
            });
        }
        Ok(())
    }

    /// The free response X₀ = Φ·x₀ + Λ·(w₀…w_{N−1}) and the gradient of the cost in U.
    fn free_response_and_gradient(
        &self,
        x0: &[f64; STATES],
        reference: &[[f64; 2]],
    ) -> (DVector<f64>, DVector<f64>) {
        let horizon = self.settings.horizon;
        let w_dynamics =
            DVector::from_iterator(2 * horizon, reference[..horizon].iter().flatten().copied());
        let free = &self.phi * DVector::from_column_slice(x0) + &self.lambda * w_dynamics;
        // Stage terms x_kᵀ·M·x_k + 2·x_kᵀ·N·w_k for k = 1…N.
        let mut weighted = DVector::<f64>::zeros(STATES * horizon);
        for k in 0..horizon {
            let x_k = free.rows(STATES * k, STATES);
            let w_k = DVector::from_column_slice(&reference[k + 1]);
            weighted
                .rows_mut(STATES * k, STATES)
                .copy_from(&(&self.m * x_k + &self.n * w_k));
        }
        let gradient = 2.0 * self.gamma.transpose() * weighted;
        (free, gradient)
    }

    fn plan_of(&self, free: &DVector<f64>, u: Vec<f64>) -> Plan {
        let x = free + &self.gamma * DVector::from_column_slice(&u);
        let states = (0..self.settings.horizon)
            .map(|k| {
                let mut state = [0.0; STATES];
                state.copy_from_slice(x.rows(STATES * k, STATES).as_slice());
                state
            })
            .collect();
        Plan {
            acceleration_rad_s2: u,
            states,
        }
    }

    /// The unconstrained optimum of the condensed QP (a Cholesky solve): from state `x0`,
    /// with the vehicle's `reference` w₀…w_N (N + 1 samples).
    pub fn unconstrained_plan(
        &self,
        x0: &[f64; STATES],
        reference: &[[f64; 2]],
    ) -> Result<Plan, MpcError> {
        self.check_reference(reference)?;
        let (free, gradient) = self.free_response_and_gradient(x0, reference);
        let cholesky = self
            .hessian
            .clone()
            .cholesky()
            .ok_or_else(|| MpcError::Solver("the Hessian is not positive definite".into()))?;
        let u = -cholesky.solve(&gradient);
        Ok(self.plan_of(&free, u.as_slice().to_vec()))
    }

    /// The same problem by the backward Riccati recursion of the finite-horizon affine LQ
    /// problem, then rolled forward: the independent check of [`Self::unconstrained_plan`].
    pub fn riccati_plan(
        &self,
        x0: &[f64; STATES],
        reference: &[[f64; 2]],
    ) -> Result<Plan, MpcError> {
        self.check_reference(reference)?;
        let horizon = self.settings.horizon;
        let r = self.settings.weight_acceleration;
        let w = |k: usize| DVector::from_column_slice(&reference[k]);
        // V_k(x) = xᵀ·P_k·x + 2·p_kᵀ·x + const, from V_N = stage N.
        let mut p_mat = self.m.clone();
        let mut p_vec = &self.n * w(horizon);
        // Feedback u_k = K_k·x + κ_k for k = N−1 … 0.
        let mut gains: Vec<(RowDVector<f64>, f64)> =
            vec![(RowDVector::zeros(STATES), 0.0); horizon];
        for k in (0..horizon).rev() {
            let bt_p = self.b.transpose() * &p_mat;
            let g = r + (&bt_p * &self.b)[(0, 0)];
            let gain = -(&bt_p * &self.a) / g;
            let kappa =
                -((&bt_p * &self.e * w(k))[(0, 0)] + (self.b.transpose() * &p_vec)[(0, 0)]) / g;
            gains[k] = (gain.clone(), kappa);
            if k == 0 {
                break;
            }
            let closed = &self.a + &self.b * &gain;
            let drift = &self.b * kappa + &self.e * w(k);
            let new_p =
                &self.m + gain.transpose() * r * &gain + closed.transpose() * &p_mat * &closed;
            let new_p_vec = &self.n * w(k)
                + gain.transpose() * (r * kappa)
                + closed.transpose() * (&p_mat * &drift + &p_vec);
            p_mat = new_p;
            p_vec = new_p_vec;
        }
        let mut x = DVector::from_column_slice(x0);
        let mut u_all = Vec::with_capacity(horizon);
        let mut states = Vec::with_capacity(horizon);
        for (k, (gain, kappa)) in gains.iter().enumerate() {
            let u = (gain * &x)[(0, 0)] + kappa;
            x = &self.a * &x + &self.b * u + &self.e * w(k);
            let mut state = [0.0; STATES];
            state.copy_from_slice(x.as_slice());
            u_all.push(u);
            states.push(state);
        }
        Ok(Plan {
            acceleration_rad_s2: u_all,
            states,
        })
    }

    /// The constrained optimum (Clarabel): tilt, tilt rate and tilt acceleration within
    /// their limits on every step of the horizon. The solver is set up on the first call
    /// (its Hessian and constraint matrix do not change) and then only given the new
    /// gradient and bounds.
    pub fn plan(&mut self, x0: &[f64; STATES], reference: &[[f64; 2]]) -> Result<Plan, MpcError> {
        self.check_reference(reference)?;
        let s = self.settings;
        let horizon = s.horizon;
        let (free, gradient) = self.free_response_and_gradient(x0, reference);
        // Rows: +α_k ≤ max, −α_k ≤ max, +α̇_k, −α̇_k, +u_k, −u_k.
        let rows = 6 * horizon;
        let mut bounds = vec![0.0; rows];
        for k in 0..horizon {
            for (block, state, limit) in [(0, 0, s.max_tilt_rad), (2, 1, s.max_tilt_rate_rad_s)] {
                let value = free[STATES * k + state];
                bounds[block * horizon + k] = limit - value;
                bounds[(block + 1) * horizon + k] = limit + value;
            }
            bounds[4 * horizon + k] = s.max_tilt_acceleration_rad_s2;
            bounds[5 * horizon + k] = s.max_tilt_acceleration_rad_s2;
        }
        let solver_error = |e: &dyn std::fmt::Debug| MpcError::Solver(format!("{e:?}"));
        match self.solver.0.as_mut() {
            Some(solver) => {
                solver
                    .update_q(&gradient.as_slice().to_vec())
                    .map_err(|e| solver_error(&e))?;
                solver.update_b(&bounds).map_err(|e| solver_error(&e))?;
            }
            None => {
                let mut a_rows = DMatrix::<f64>::zeros(rows, horizon);
                for k in 0..horizon {
                    for (block, state) in [(0, 0), (2, 1)] {
                        let row = self.gamma.row(STATES * k + state);
                        a_rows.row_mut(block * horizon + k).copy_from(&row);
                        a_rows.row_mut((block + 1) * horizon + k).copy_from(&(-row));
                    }
                    a_rows[(4 * horizon + k, k)] = 1.0;
                    a_rows[(5 * horizon + k, k)] = -1.0;
                }
                // Data updates need the problem as given: no presolve, no dropped zeros.
                let settings = DefaultSettingsBuilder::default()
                    .verbose(false)
                    .presolve_enable(false)
                    .input_sparse_dropzeros(false)
                    .build()
                    .map_err(|e| MpcError::Solver(e.to_string()))?;
                let cones = [NonnegativeConeT(rows)];
                let solver = DefaultSolver::new(
                    &csc_of(&self.hessian),
                    gradient.as_slice(),
                    &csc_of(&a_rows),
                    &bounds,
                    &cones,
                    settings,
                )
                .map_err(|e| solver_error(&e))?;
                self.solver.0 = Some(Box::new(solver));
            }
        }
        let Some(solver) = self.solver.0.as_mut() else {
            return Err(MpcError::Solver("no solver".into()));
        };
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let u = solver.solution.x.clone();
                Ok(self.plan_of(&free, u))
            }
            other => Err(MpcError::Solver(format!("{other:?}"))),
        }
    }

    /// The cost of `plan` from `x0` with `reference` (the objective both solvers minimise).
    pub fn cost(&self, plan: &Plan, reference: &[[f64; 2]]) -> f64 {
        let s = &self.settings;
        let mut total = 0.0;
        for (k, state) in plan.states.iter().enumerate() {
            let err = self.perceived_error(state, reference[k + 1]);
            total +=
                self.weights[(0, 0)] * err[0] * err[0] + self.weights[(1, 1)] * err[1] * err[1];
            total += s.weight_tilt * state[0] * state[0] + s.weight_tilt_rate * state[1] * state[1];
        }
        total
            + plan
                .acceleration_rad_s2
                .iter()
                .map(|u| s.weight_acceleration * u * u)
                .sum::<f64>()
    }
}

/// The predictive tilt of both axes at the stage's tick: a plan every `step_s` from the
/// model's state and the vehicle's newest motion held over the horizon (no preview), its
/// first acceleration held over the step (the model's zero-order hold) and integrated at the
/// tick; a failed solve stops the tilt rate within the step's acceleration limit and is
/// counted.
#[derive(Debug, Clone)]
pub struct PredictiveTilt {
    axes: [TiltMpc; 2],
    /// The model states of roll and pitch at the start of the current step.
    states: [[f64; STATES]; 2],
    /// The held accelerations of the current step, rad/s².
    acceleration_rad_s2: [f64; 2],
    /// The tilts and rates at the tick, rad, rad/s.
    tilt_rad: [f64; 2],
    tilt_rate_rad_s: [f64; 2],
    /// The vehicle on each axis at the start of the step: (force, rate).
    step_reference: [[f64; 2]; 2],
    ticks_per_step: u32,
    tick_in_step: u32,
    tick_s: f64,
    reference: Vec<[f64; 2]>,
    solves: u64,
    fallbacks: u64,
}

impl PredictiveTilt {
    /// Roll and pitch planners with their settings, running at `tick_s`; the step must be a
    /// whole number of ticks, the same on both axes, and so must the horizon.
    pub fn new(settings: [MpcSettings; 2], tick_s: f64) -> Result<Self, MpcError> {
        let [roll, pitch] = settings;
        let ratio = roll.step_s / tick_s;
        check(
            "step_s",
            roll.step_s,
            tick_s > 0.0
                && (ratio - ratio.round()).abs() < 1e-9
                && ratio.round() >= 1.0
                && pitch.step_s == roll.step_s
                && pitch.horizon == roll.horizon,
            "a whole number of ticks, with one step and horizon for both axes",
        )?;
        Ok(Self {
            axes: [
                TiltMpc::new(TiltAxis::Roll, roll)?,
                TiltMpc::new(TiltAxis::Pitch, pitch)?,
            ],
            states: [[0.0; STATES]; 2],
            acceleration_rad_s2: [0.0; 2],
            tilt_rad: [0.0; 2],
            tilt_rate_rad_s: [0.0; 2],
            step_reference: [[0.0; 2]; 2],
            ticks_per_step: ratio.round() as u32,
            tick_in_step: 0,
            tick_s,
            reference: vec![[0.0; 2]; roll.horizon + 1],
            solves: 0,
            fallbacks: 0,
        })
    }

    /// One tick with the vehicle's specific force (f_x, f_y) and body rates (p, q): the
    /// roll and pitch and their rates, rad and rad/s.
    pub fn step(
        &mut self,
        f_x_m_s2: f64,
        f_y_m_s2: f64,
        p_rad_s: f64,
        q_rad_s: f64,
    ) -> [[f64; 2]; 2] {
        if self.tick_in_step == 0 {
            let references = [[f_y_m_s2, p_rad_s], [f_x_m_s2, q_rad_s]];
            for axis in 0..2 {
                self.plan_axis(axis, references[axis]);
            }
            self.step_reference = references;
        }
        let dt = self.tick_s;
        for axis in 0..2 {
            let u = self.acceleration_rad_s2[axis];
            self.tilt_rad[axis] += self.tilt_rate_rad_s[axis] * dt + 0.5 * u * dt * dt;
            self.tilt_rate_rad_s[axis] += u * dt;
        }
        self.tick_in_step += 1;
        if self.tick_in_step == self.ticks_per_step {
            self.tick_in_step = 0;
            for axis in 0..2 {
                let (a, b, e) = self.axes[axis].model();
                let x = a * DVector::from_column_slice(&self.states[axis])
                    + b * self.acceleration_rad_s2[axis]
                    + e * DVector::from_column_slice(&self.step_reference[axis]);
                self.states[axis].copy_from_slice(x.as_slice());
                // The tick's integration is the model's own (constant acceleration): keep
                // the two exactly equal against rounding.
                self.states[axis][0] = self.tilt_rad[axis];
                self.states[axis][1] = self.tilt_rate_rad_s[axis];
            }
        }
        [
            [self.tilt_rad[0], self.tilt_rate_rad_s[0]],
            [self.tilt_rad[1], self.tilt_rate_rad_s[1]],
        ]
    }

    fn plan_axis(&mut self, axis: usize, vehicle: [f64; 2]) {
        self.reference.fill(vehicle);
        self.solves += 1;
        let mpc = &mut self.axes[axis];
        let limit = mpc.settings().max_tilt_acceleration_rad_s2;
        self.acceleration_rad_s2[axis] = match mpc.plan(&self.states[axis], &self.reference) {
            Ok(plan) => plan.acceleration_rad_s2[0].clamp(-limit, limit),
            Err(_) => {
                self.fallbacks += 1;
                // Stop rotating as fast as allowed.
                let step_s = mpc.settings().step_s;
                (-self.tilt_rate_rad_s[axis] / step_s).clamp(-limit, limit)
            }
        };
    }

    /// Plans made so far (both axes).
    pub fn solves(&self) -> u64 {
        self.solves
    }

    /// Plans that failed and were replaced by stopping the tilt rate.
    pub fn fallbacks(&self) -> u64 {
        self.fallbacks
    }

    /// Back to level with every state at rest.
    pub fn reset(&mut self) {
        self.states = [[0.0; STATES]; 2];
        self.acceleration_rad_s2 = [0.0; 2];
        self.tilt_rad = [0.0; 2];
        self.tilt_rate_rad_s = [0.0; 2];
        self.tick_in_step = 0;
    }
}

/// A dense matrix in Clarabel's compressed-column form (exact zeros left out).
fn csc_of(matrix: &DMatrix<f64>) -> CscMatrix<f64> {
    let (m, n) = matrix.shape();
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..n {
        for i in 0..m {
            let v = matrix[(i, j)];
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn settings() -> MpcSettings {
        MpcSettings {
            step_s: 0.02,
            horizon: 50,
            weight_specific_force: 1.0,
            weight_angular_velocity: 10.0,
            weight_tilt: 0.5,
            weight_tilt_rate: 0.0,
            weight_acceleration: 0.01,
            max_tilt_rad: 7f64.to_radians(),
            max_tilt_rate_rad_s: 3f64.to_radians(),
            max_tilt_acceleration_rad_s2: 1.0,
        }
    }

    fn constant(force_m_s2: f64, rate_rad_s: f64, samples: usize) -> Vec<[f64; 2]> {
        vec![[force_m_s2, rate_rad_s]; samples]
    }

    /// The discrete model against an independent integration of the continuous equations
    /// (RK4 at 0.1 ms over one 20 ms step, the input and the vehicle held).
    #[test]
    fn the_discrete_model_is_the_continuous_one_held_over_a_step() {
        let mpc = TiltMpc::new(TiltAxis::Roll, settings()).unwrap();
        let (a, b, e) = mpc.model();
        let x0 = [0.02, -0.01, 0.3, -0.05, 0.01, 0.002];
        let (u, w) = (0.4, [1.5, 0.03]);
        let discrete =
            a * DVector::from_column_slice(&x0) + b * u + e * DVector::from_column_slice(&w);
        let (a2, a1) = (
            OTOLITH_TAU_LONG_S * OTOLITH_TAU_SHORT_S,
            OTOLITH_TAU_LONG_S + OTOLITH_TAU_SHORT_S,
        );
        let (b2, b1) = (
            MEIRY_TAU_L_ROLL_S * CANAL_TAU_A_S,
            MEIRY_TAU_L_ROLL_S + CANAL_TAU_A_S,
        );
        let f = |x: &[f64; 6]| -> [f64; 6] {
            [
                x[1],
                u,
                x[3],
                (GRAVITY_M_S2 * x[0] - w[0] - x[2] - a1 * x[3]) / a2,
                x[5],
                (x[1] - w[1] - x[4] - b1 * x[5]) / b2,
            ]
        };
        let mut x = x0;
        let h = 1e-4;
        for _ in 0..200 {
            let add = |x: &[f64; 6], k: &[f64; 6], s: f64| {
                let mut out = *x;
                for i in 0..6 {
                    out[i] += s * k[i];
                }
                out
            };
            let k1 = f(&x);
            let k2 = f(&add(&x, &k1, 0.5 * h));
            let k3 = f(&add(&x, &k2, 0.5 * h));
            let k4 = f(&add(&x, &k3, h));
            for i in 0..6 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        for i in 0..6 {
            assert!(
                (discrete[i] - x[i]).abs() < 1e-9,
                "state {i}: {} vs {}",
                discrete[i],
                x[i]
            );
        }
    }

    /// Without active constraints the condensed QP's optimum is the finite-horizon LQ
    /// solution by the Riccati recursion, and Clarabel finds it too.
    #[test]
    fn unconstrained_the_qp_optimum_is_the_riccati_solution() {
        for axis in [TiltAxis::Roll, TiltAxis::Pitch] {
            let mut mpc = TiltMpc::new(axis, settings()).unwrap();
            // A small lateral force ramp and a rate pulse: no limit is reached.
            let reference: Vec<[f64; 2]> = (0..=50)
                .map(|k| {
                    let t = k as f64 * 0.02;
                    [0.2 * t.min(0.5), if t < 0.3 { 0.005 } else { 0.0 }]
                })
                .collect();
            let x0 = [0.001, 0.0, 0.0, 0.0, 0.0, 0.0];
            let qp = mpc.unconstrained_plan(&x0, &reference).unwrap();
            let lq = mpc.riccati_plan(&x0, &reference).unwrap();
            let scale = lq
                .acceleration_rad_s2
                .iter()
                .fold(0.0_f64, |m, u| m.max(u.abs()));
            assert!(scale > 1e-4, "{axis:?}: the plan does something ({scale})");
            for (k, (a, b)) in qp
                .acceleration_rad_s2
                .iter()
                .zip(&lq.acceleration_rad_s2)
                .enumerate()
            {
                assert!(
                    (a - b).abs() < 1e-9 * scale.max(1.0) + 1e-12,
                    "{axis:?} step {k}: {a} vs {b}"
                );
            }
            let constrained = mpc.plan(&x0, &reference).unwrap();
            for (k, (a, b)) in constrained
                .acceleration_rad_s2
                .iter()
                .zip(&lq.acceleration_rad_s2)
                .enumerate()
            {
                assert!(
                    (a - b).abs() < 1e-4 * scale,
                    "{axis:?} step {k}: {a} vs {b}"
                );
            }
            let (c_qp, c_lq) = (mpc.cost(&qp, &reference), mpc.cost(&lq, &reference));
            assert!(
                (c_qp - c_lq).abs() <= 1e-9 * c_lq.abs().max(1e-12),
                "{c_qp} {c_lq}"
            );
        }
    }

    /// A sustained 5 m/s² (half a g) lateral step asks for more tilt than allowed, faster than
    /// allowed: every step of the plan keeps tilt, tilt rate and acceleration within their
    /// limits, and it costs more than the unconstrained plan, which breaks them.
    #[test]
    fn constraints_hold_on_every_step() {
        let s = settings();
        let mut mpc = TiltMpc::new(TiltAxis::Roll, s).unwrap();
        let reference = constant(5.0, 0.0, 51);
        let x0 = [0.0; STATES];
        let plan = mpc.plan(&x0, &reference).unwrap();
        let tol = 1e-6;
        for (k, state) in plan.states.iter().enumerate() {
            assert!(
                state[0].abs() <= s.max_tilt_rad + tol,
                "step {k}: {state:?}"
            );
            assert!(
                state[1].abs() <= s.max_tilt_rate_rad_s + tol,
                "step {k}: {state:?}"
            );
        }
        for u in &plan.acceleration_rad_s2 {
            assert!(u.abs() <= s.max_tilt_acceleration_rad_s2 + tol);
        }
        let free = mpc.unconstrained_plan(&x0, &reference).unwrap();
        let broke = free
            .states
            .iter()
            .any(|x| x[1].abs() > s.max_tilt_rate_rad_s * 1.01);
        assert!(broke, "the unconstrained plan exceeds the rate threshold");
        assert!(mpc.cost(&plan, &reference) > mpc.cost(&free, &reference));
        // The set-up solver, given only a new gradient and new bounds, plans as a fresh one.
        let other = constant(-2.0, 0.01, 51);
        let x1 = plan.states[9];
        let updated = mpc.plan(&x1, &other).unwrap();
        let fresh = TiltMpc::new(TiltAxis::Roll, s)
            .unwrap()
            .plan(&x1, &other)
            .unwrap();
        // (Within the interior point's tolerance: its scaling is the first problem's.)
        let scale = fresh
            .acceleration_rad_s2
            .iter()
            .fold(0.0_f64, |m, u| m.max(u.abs()));
        for (a, b) in updated
            .acceleration_rad_s2
            .iter()
            .zip(&fresh.acceleration_rad_s2)
        {
            assert!((a - b).abs() < 1e-3 * scale, "{a} vs {b}");
        }
        // The tilt goes the right way at the rate limit: a left turn's f_y > 0 is cued by a
        // positive roll.
        assert!(plan.states[49][0] > 0.0);
        assert!(
            (plan.states[10][1] - s.max_tilt_rate_rad_s).abs() < 1e-4,
            "{:?}",
            plan.states[10]
        );
    }

    /// Braking (f_x < 0) is cued nose-down (pitch > 0, felt as f_x = −g·sin θ < 0), and the
    /// perceived difference shrinks against doing nothing.
    #[test]
    fn a_braking_step_is_cued_nose_down() {
        let mut mpc = TiltMpc::new(TiltAxis::Pitch, settings()).unwrap();
        let reference = constant(-3.0, 0.0, 51);
        let x0 = [0.0; STATES];
        let plan = mpc.plan(&x0, &reference).unwrap();
        assert!(plan.states.iter().all(|x| x[0] >= -1e-9), "never nose-up");
        assert!(
            plan.states[49][0] > 1f64.to_radians(),
            "{:?}",
            plan.states[49]
        );
        // Doing nothing: the platform stays level while the vehicle brakes.
        let (a, _, e) = mpc.model();
        let mut x = DVector::<f64>::zeros(STATES);
        let idle_states: Vec<[f64; STATES]> = (0..50)
            .map(|k| {
                x = a * &x + e * DVector::from_column_slice(&reference[k]);
                let mut state = [0.0; STATES];
                state.copy_from_slice(x.as_slice());
                state
            })
            .collect();
        let idle = Plan {
            acceleration_rad_s2: vec![0.0; 50],
            states: idle_states,
        };
        let err = |p: &Plan| -> f64 {
            p.states
                .iter()
                .enumerate()
                .map(|(k, x)| mpc.perceived_error(x, reference[k + 1])[0].powi(2))
                .sum()
        };
        // Within the 1 s horizon the 3 °/s rate threshold lets the tilt reach about 3°,
        // 0.5 of the 3 m/s²: the perceived error falls, by about a tenth.
        assert!(
            err(&plan) < 0.95 * err(&idle),
            "{} vs {}",
            err(&plan),
            err(&idle)
        );
    }

    #[test]
    fn bad_settings_and_references_are_named() {
        let err = TiltMpc::new(
            TiltAxis::Roll,
            MpcSettings {
                weight_acceleration: 0.0,
                ..settings()
            },
        )
        .unwrap_err();
        assert!(err.to_string().contains("weight_acceleration"), "{err}");
        let mut mpc = TiltMpc::new(TiltAxis::Roll, settings()).unwrap();
        let err = mpc
            .plan(&[0.0; STATES], &constant(1.0, 0.0, 10))
            .unwrap_err();
        assert_eq!(
            err,
            MpcError::Reference {
                got: 10,
                needed: 51
            }
        );
    }
}
