//! # EFDS inverse and forward kinematics
//!
//! The pure core of the `ik` stage: the wanted platform pose (from the MCA) in, the
//! actuator strokes of the configured mechanism out (docs/models.md §2), for every mechanism of
//! `[platform]`: `rps3` (the rig), `psu3`, `spu3`, `spu4` and `stewart6`.
//!
//! **rps3.** Each revolute base joint keeps its leg in the plane through A_i normal to its
//! axis u_i: `(B_i − A_i)·u_i = 0`, `B_i = r + R·b_i`, `r = (x, y, neutral_height_m +
//! heave)`, `R = Rz(ψ)·Ry(θ)·Rx(φ)`. These three constraints fix the parasitic surge x,
//! sway y and yaw ψ; they are solved by Newton's method warm-started from the last
//! solution, for any geometry. The degrees of freedom are heave, roll, pitch; the wanted
//! surge, sway and yaw are ignored and the forced ones reported.
//!
//! **psu3, spu3, spu4, stewart6** (module `direct`): the strokes are explicit functions of
//! the pose; the passive-centre platforms turn about `passive_centre_m`. Their degrees of
//! freedom ([`Ik::dofs`]) are heave, roll, pitch (psu3, spu3), + yaw (spu4), all six
//! (stewart6); the other pose components are held at 0 by the central chain: the wanted
//! values are ignored and 0 is reported.
//!
//! Strokes are leg lengths (psu3: carriage heights) minus `leg_length_at_zero_stroke_m`.
//! The stroke velocities follow from the pose rates through the Jacobian d strokes /
//! d(degrees of freedom) (for rps3 including the parasitic motion, by the implicit
//! function theorem on the constraints). [`Ik::forward`] inverts the strokes back into a
//! pose by Newton's method from the last solution. Out-of-stroke poses are never clamped:
//! their strokes are reported with the violated limits and `reachable = 0`; the watchdog
//! decides.

mod direct;
mod error;
pub mod mobility;
mod post4;
mod rotation;
mod rps3;
mod verdict;

pub use error::IkError;
pub use post4::car as post4_car;
pub use verdict::{StrokeLimit, StrokeViolation, Violations, RPS3_ACTUATORS};

use efds_config::platform::Mechanism;
use nalgebra::{Matrix3, Matrix4, SMatrix, Vector3};
use shared_types::{ActuatorCommand, PlatformPose, Pose6, PoseRate6, MAX_ACTUATORS};

use direct::DirectGeometry;
use post4::RigInverse;
use rps3::Rps3Geometry;

/// A stroke within this distance outside a limit still counts as inside, m: rounding of an
/// exact ±0.175 m heave must not flip the verdict; far below anything the PLC resolves
/// (0.01 mm).
const STROKE_LIMIT_TOLERANCE_M: f64 = 1e-9;
/// SVD sweeps allowed for the condition number (converges in a handful).
const SVD_MAX_ITERATIONS: usize = 100;
/// Below this ratio σ_min/σ_max the leg Jacobian counts as singular.
const SINGULAR_SIGMA_RATIO: f64 = 1e-12;
/// Newton iterations of the forward kinematics.
const FK_MAX_ITERATIONS: u32 = 50;
/// The forward kinematics has converged when every stroke matches to this, m.
const FK_TOLERANCE_M: f64 = 1e-13;

/// The pose components, in the order of [`pose_array`]: surge, sway, heave (m), roll,
/// pitch, yaw (rad).
pub const POSE_COMPONENTS: [&str; 6] = [
    "surge_m",
    "sway_m",
    "heave_m",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
];

/// The pose as (surge, sway, heave, roll, pitch, yaw).
pub fn pose_array(pose: &Pose6) -> [f64; 6] {
    [
        pose.surge_m,
        pose.sway_m,
        pose.heave_m,
        pose.roll_rad,
        pose.pitch_rad,
        pose.yaw_rad,
    ]
}

/// The pose of (surge, sway, heave, roll, pitch, yaw).
pub fn pose_from_array(v: &[f64; 6]) -> Pose6 {
    Pose6 {
        surge_m: v[0],
        sway_m: v[1],
        heave_m: v[2],
        roll_rad: v[3],
        pitch_rad: v[4],
        yaw_rad: v[5],
    }
}

fn rate_array(rate: &PoseRate6) -> [f64; 6] {
    [
        rate.surge_m_s,
        rate.sway_m_s,
        rate.heave_m_s,
        rate.roll_rad_s,
        rate.pitch_rad_s,
        rate.yaw_rad_s,
    ]
}

fn rate_from_array(v: &[f64; 6]) -> PoseRate6 {
    PoseRate6 {
        surge_m_s: v[0],
        sway_m_s: v[1],
        heave_m_s: v[2],
        roll_rad_s: v[3],
        pitch_rad_s: v[4],
        yaw_rad_s: v[5],
    }
}

/// The degrees of freedom of a mechanism: indices into [`POSE_COMPONENTS`].
pub fn dofs(mechanism: Mechanism) -> &'static [usize] {
    match mechanism {
        Mechanism::Rps3 | Mechanism::Psu3 | Mechanism::Spu3 | Mechanism::Post4 => &[2, 3, 4],
        Mechanism::Spu4 => &[2, 3, 4, 5],
        Mechanism::Stewart6 => &[0, 1, 2, 3, 4, 5],
    }
}

/// One IK solution with its verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// The pose the strokes realise, relative to neutral: the wanted degrees of freedom
    /// and the others as the mechanism forces them (rps3: the parasitic surge x, sway y,
    /// yaw ψ of the platform origin, 0 at neutral on the default rig; the passive-centre
    /// mechanisms: 0).
    pub pose: Pose6,
    /// Rates of that pose.
    pub rate: PoseRate6,
    /// Number of actuators: slots ≥ this of the arrays below are 0.
    pub actuator_count: usize,
    /// Leg length |B_i − A_i| (psu3: slider carriage height above A_i), m.
    pub leg_length_m: [f64; MAX_ACTUATORS],
    /// Stroke of each actuator from its retracted end, m, unclamped.
    pub stroke_m: [f64; MAX_ACTUATORS],
    /// Stroke velocity of each actuator, m/s.
    pub stroke_velocity_m_s: [f64; MAX_ACTUATORS],
    /// The inverse Jacobian d stroke_i / d dof_j, j in the order of [`Ik::dofs`] (m/m,
    /// m/rad); rows and columns ≥ `actuator_count` are 0.
    pub jacobian: SMatrix<f64, MAX_ACTUATORS, MAX_ACTUATORS>,
    /// Condition number σ_max/σ_min of that square Jacobian (mixed units m/m and m/rad,
    /// so it depends on them).
    pub condition_number: f64,
    /// The stroke limits this solution violates (empty: reachable).
    pub violations: Violations,
}

impl IkSolution {
    /// True when every stroke is within its limits.
    pub fn is_reachable(&self) -> bool {
        self.violations.is_empty()
    }

    /// The strokes of the actuators in use, m.
    pub fn strokes_m(&self) -> &[f64] {
        &self.stroke_m[..self.actuator_count]
    }
}

/// One forward-kinematics solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FkSolution {
    /// The pose, relative to neutral (as [`IkSolution::pose`]).
    pub pose: Pose6,
    /// Newton iterations spent.
    pub iterations: u32,
    /// Condition number of the Jacobian at the pose.
    pub condition_number: f64,
    /// The inverse Jacobian at the pose, d stroke_i / d dof_j (as
    /// [`IkSolution::jacobian`]): pose rates from stroke velocities solve J·ṗ = q̇.
    pub jacobian: SMatrix<f64, MAX_ACTUATORS, MAX_ACTUATORS>,
    /// The pose's strokes are within the limits.
    pub reachable: bool,
    /// post4: the warp of the strokes, m: the part of them no rigid pose makes, along
    /// [`POST4_WARP`] (0 for the other mechanisms).
    pub warp_m: f64,
}

/// post4: the stroke change per metre of warp, posts 1 front left, 2 rear left, 3 front
/// right, 4 rear right: the diagonals against each other. No rigid motion of the car makes
/// it (for posts at the corners of a rectangle it is orthogonal to heave, roll and pitch);
/// it is the fourth column of post4's Jacobian, so that the Jacobian is square.
pub const POST4_WARP: [f64; 4] = [0.5, -0.5, -0.5, 0.5];

#[derive(Debug, Clone)]
enum Model {
    Rps3(Rps3Geometry),
    Direct(DirectGeometry),
}

/// The inverse (and forward) kinematics stage of the configured mechanism.
#[derive(Debug, Clone)]
pub struct Ik {
    model: Model,
    mechanism: Mechanism,
    actuator_count: usize,
    leg_length_at_zero_stroke_m: [f64; MAX_ACTUATORS],
    stroke_min_m: f64,
    stroke_max_m: f64,
    neutral_height_m: f64,
    /// rps3: parasitic (x m, y m, ψ rad) of the neutral pose: the cold start.
    neutral_parasitic: Vector3<f64>,
    /// rps3: parasitic (x, y, ψ) of the last converged solution: the warm start.
    last_parasitic: Vector3<f64>,
    neutral_strokes_m: [f64; MAX_ACTUATORS],
    /// The last forward-kinematics pose: its warm start.
    last_fk_pose: [f64; 6],
    /// The last command that was reachable (initially the neutral one), with zero rates:
    /// what `step` holds when a pose has no solution.
    last_good: ActuatorCommand,
    /// post4 in the pipeline ([`Ik::with_tick`]): the inverse comfort model.
    rig: Option<RigInverse>,
}

impl Ik {
    /// An IK for the `[platform]` parameters, solved once at the neutral pose.
    ///
    /// Fails when the parameters are invalid, or the neutral pose has no solution, is
    /// singular or outside the stroke (the error names the actuator).
    pub fn new(params: &efds_config::PlatformParams) -> Result<Self, IkError> {
        params.validate()?;
        let model = if params.mechanism == Mechanism::Rps3 {
            Model::Rps3(Rps3Geometry::from_params(params)?)
        } else {
            Model::Direct(DirectGeometry::from_params(params))
        };
        let actuator_count = params.actuator_count().min(MAX_ACTUATORS);
        let mut leg_length_at_zero_stroke_m = [0.0; MAX_ACTUATORS];
        for (slot, length) in leg_length_at_zero_stroke_m
            .iter_mut()
            .zip(&params.leg_length_at_zero_stroke_m)
        {
            *slot = *length;
        }
        let mut ik = Self {
            model,
            mechanism: params.mechanism,
            actuator_count,
            leg_length_at_zero_stroke_m,
            stroke_min_m: params.stroke_min_m,
            stroke_max_m: params.stroke_max_m,
            neutral_height_m: params.neutral_height_m,
            neutral_parasitic: Vector3::zeros(),
            last_parasitic: Vector3::zeros(),
            neutral_strokes_m: [0.0; MAX_ACTUATORS],
            last_fk_pose: [0.0; 6],
            last_good: ActuatorCommand::default(),
            rig: None,
        };
        if params.mechanism == Mechanism::Post4 {
            check_post4_car(params)?;
        }
        let neutral = ik.solve(&Pose6::default(), &PoseRate6::default())?;
        if let Some(v) = neutral.violations.iter().next() {
            return Err(IkError::NeutralOutOfStroke {
                actuator_index: v.actuator_index,
                stroke_m: v.stroke_m,
                stroke_min_m: ik.stroke_min_m,
                stroke_max_m: ik.stroke_max_m,
            });
        }
        ik.neutral_parasitic = ik.last_parasitic;
        ik.neutral_strokes_m = neutral.stroke_m;
        ik.last_fk_pose = pose_array(&neutral.pose);
        ik.last_good = command_from(&neutral, true);
        Ok(ik)
    }

    /// The IK of the pipeline's stage, stepped once every `tick_period_s`: for every
    /// mechanism but post4 the same as [`Ik::new`]; for post4 [`Ik::step`] then computes the
    /// posts through the car's inverse comfort model (module `post4`) instead of placing
    /// them rigidly. Tools that want the geometry alone (workspace, forward kinematics) use
    /// [`Ik::new`].
    pub fn with_tick(
        params: &efds_config::PlatformParams,
        tick_period_s: f64,
    ) -> Result<Self, IkError> {
        let mut ik = Self::new(params)?;
        if params.mechanism == Mechanism::Post4 {
            ik.rig = Some(
                RigInverse::new(tick_period_s, params.post4_motion_filter_hz)
                    .map_err(|e| IkError::Post4Inverse(e.to_string()))?,
            );
        }
        Ok(ik)
    }

    /// post4 in the pipeline: the filtered wanted body motion (heave, roll, pitch and their
    /// rates) the last step computed the posts for; `None` for the other mechanisms.
    pub fn post4_target(&self) -> Option<(Pose6, PoseRate6)> {
        self.rig.as_ref().map(RigInverse::filtered)
    }

    /// post4 in the pipeline: ticks whose wanted motion would have lifted a wheel off its
    /// post (0 otherwise).
    pub fn lift_off_ticks(&self) -> u64 {
        self.rig.as_ref().map_or(0, RigInverse::lift_off_steps)
    }

    /// The configured mechanism.
    pub fn mechanism(&self) -> Mechanism {
        self.mechanism
    }

    /// Number of actuators.
    pub fn actuator_count(&self) -> usize {
        self.actuator_count
    }

    /// The degrees of freedom: indices into [`POSE_COMPONENTS`], in Jacobian column order.
    pub fn dofs(&self) -> &'static [usize] {
        dofs(self.mechanism)
    }

    /// The stroke limits (min, max), m.
    pub fn stroke_limits_m(&self) -> (f64, f64) {
        (self.stroke_min_m, self.stroke_max_m)
    }

    /// One tick: the strokes for the wanted pose.
    ///
    /// Reachable: the solution, `reachable = 1`. Outside the stroke: the unclamped
    /// strokes, `reachable = 0`. No solution or non-finite input: the last reachable
    /// command with zero rates, `reachable = 0`. The header is left default (the shell
    /// copies it).
    pub fn step(&mut self, pose: &PlatformPose) -> ActuatorCommand {
        if self.rig.is_some() {
            return self.step_post4(pose);
        }
        match self.solve(&pose.pose, &pose.rate) {
            Ok(solution) => {
                let reachable = solution.is_reachable();
                let command = command_from(&solution, reachable);
                if reachable {
                    self.last_good = command;
                }
                command
            }
            Err(_) => ActuatorCommand {
                rate: PoseRate6::default(),
                stroke_velocity_m_s: [0.0; MAX_ACTUATORS],
                reachable: 0,
                ..self.last_good
            },
        }
    }

    /// post4 in the pipeline: the posts of the inverse comfort model for the filtered wanted
    /// motion. The reported pose and rate are what the posts make (the plane through the
    /// post tops, by forward kinematics, and its rate from the stroke velocities), as the
    /// watchdog checks of every command; the car's body moves from there through its
    /// suspension as the inverse model wants.
    fn step_post4(&mut self, pose: &PlatformPose) -> ActuatorCommand {
        let hold = ActuatorCommand {
            rate: PoseRate6::default(),
            stroke_velocity_m_s: [0.0; MAX_ACTUATORS],
            reachable: 0,
            ..self.last_good
        };
        if check_finite(&pose.pose, &pose.rate).is_err() {
            return hold;
        }
        let Some(rig) = self.rig.as_mut() else {
            return hold;
        };
        let Ok((posts_m, velocities_m_s)) = rig.step(&pose.pose) else {
            return hold;
        };
        let mut stroke_m = [0.0; MAX_ACTUATORS];
        let mut stroke_velocity_m_s = [0.0; MAX_ACTUATORS];
        for i in 0..4 {
            stroke_m[i] = self.neutral_strokes_m[i] + posts_m[i];
            stroke_velocity_m_s[i] = velocities_m_s[i];
        }
        let Ok(made) = self.forward(&stroke_m[..4]) else {
            return hold;
        };
        // d strokes = J · d(heave, roll, pitch, warp): the rates the velocities make.
        let jacobian = made.jacobian.fixed_view::<4, 4>(0, 0).into_owned();
        let velocities = nalgebra::Vector4::from_column_slice(&stroke_velocity_m_s[..4]);
        let Some(rates) = jacobian.lu().solve(&velocities) else {
            return hold;
        };
        let reachable = Violations::check(
            &stroke_m[..4],
            self.stroke_min_m,
            self.stroke_max_m,
            STROKE_LIMIT_TOLERANCE_M,
        )
        .is_empty();
        let command = ActuatorCommand {
            pose: made.pose,
            rate: PoseRate6 {
                heave_m_s: rates[0],
                roll_rad_s: rates[1],
                pitch_rad_s: rates[2],
                ..PoseRate6::default()
            },
            stroke_m,
            stroke_velocity_m_s,
            condition_number: made.condition_number,
            actuator_count: 4,
            reachable: u32::from(reachable),
            ..ActuatorCommand::default()
        };
        if reachable {
            self.last_good = command;
        }
        command
    }

    /// The full solution with a typed verdict, for tools and tests.
    ///
    /// Uses the pose components and rates of the mechanism's degrees of freedom
    /// ([`Ik::dofs`]); the others are ignored (the solution reports the ones the mechanism
    /// forces), but every field must be finite. For rps3 a converged solution becomes the
    /// next warm start, whether or not it is within the stroke.
    pub fn solve(&mut self, pose: &Pose6, rate: &PoseRate6) -> Result<IkSolution, IkError> {
        check_finite(pose, rate)?;
        let n = self.actuator_count;
        let dofs = dofs(self.mechanism);
        let wanted = pose_array(pose);
        let wanted_rate = rate_array(rate);
        let mut pose_out = [0.0; 6];
        let mut rate_out = [0.0; 6];
        let mut dof_rate = [0.0; MAX_ACTUATORS];
        for (k, &component) in dofs.iter().enumerate() {
            pose_out[component] = wanted[component];
            rate_out[component] = wanted_rate[component];
            dof_rate[k] = wanted_rate[component];
        }
        let mut leg_length_m = [0.0; MAX_ACTUATORS];
        let mut jacobian = SMatrix::<f64, MAX_ACTUATORS, MAX_ACTUATORS>::zeros();
        match &self.model {
            Model::Rps3(geometry) => {
                let actuated = Vector3::new(
                    self.neutral_height_m + pose.heave_m,
                    pose.roll_rad,
                    pose.pitch_rad,
                );
                // A jump (first pose, recovery after a fault) can leave the warm start in
                // another basin; the neutral solution is the fallback.
                let parasitic = match geometry.solve_parasitic(&actuated, &self.last_parasitic) {
                    Ok(parasitic) => parasitic,
                    Err(warm_error) => {
                        if self.last_parasitic == self.neutral_parasitic {
                            return Err(warm_error);
                        }
                        geometry.solve_parasitic(&actuated, &self.neutral_parasitic)?
                    }
                };
                let differential = geometry.differential(&actuated, &parasitic)?;
                let actuated_rate = Vector3::new(rate.heave_m_s, rate.roll_rad_s, rate.pitch_rad_s);
                let parasitic_rate = differential.parasitic_from_actuated * actuated_rate;
                jacobian
                    .fixed_view_mut::<3, 3>(0, 0)
                    .copy_from(&differential.stroke_from_actuated);
                leg_length_m[..3].copy_from_slice(&differential.leg_length_m);
                self.last_parasitic = parasitic;
                pose_out[0] = parasitic.x;
                pose_out[1] = parasitic.y;
                pose_out[5] = parasitic.z;
                rate_out[0] = parasitic_rate.x;
                rate_out[1] = parasitic_rate.y;
                rate_out[5] = parasitic_rate.z;
            }
            Model::Direct(geometry) => {
                let (legs, full) = geometry.legs(&pose_out)?;
                leg_length_m = legs;
                for (k, &component) in dofs.iter().enumerate() {
                    jacobian.set_column(k, &full.column(component));
                }
                if self.mechanism == Mechanism::Post4 {
                    for (i, w) in POST4_WARP.iter().enumerate() {
                        jacobian[(i, dofs.len())] = *w;
                    }
                }
            }
        }
        let condition_number = condition_number(&jacobian, n)?;
        let mut stroke_m = [0.0; MAX_ACTUATORS];
        let mut stroke_velocity_m_s = [0.0; MAX_ACTUATORS];
        for i in 0..n {
            stroke_m[i] = leg_length_m[i] - self.leg_length_at_zero_stroke_m[i];
            stroke_velocity_m_s[i] = (0..n).map(|k| jacobian[(i, k)] * dof_rate[k]).sum();
        }
        let violations = Violations::check(
            &stroke_m[..n],
            self.stroke_min_m,
            self.stroke_max_m,
            STROKE_LIMIT_TOLERANCE_M,
        );
        Ok(IkSolution {
            pose: pose_from_array(&pose_out),
            rate: rate_from_array(&rate_out),
            actuator_count: n,
            leg_length_m,
            stroke_m,
            stroke_velocity_m_s,
            jacobian,
            condition_number,
            violations,
        })
    }

    /// Forward kinematics: the pose whose strokes are `strokes_m` (one per actuator), by
    /// Newton's method on the degrees of freedom from the last forward solution (then from
    /// neutral). Does not disturb the IK's warm start.
    pub fn forward(&mut self, strokes_m: &[f64]) -> Result<FkSolution, IkError> {
        let n = self.actuator_count;
        if strokes_m.len() != n {
            return Err(IkError::StrokeCount {
                found: strokes_m.len(),
                expected: n,
            });
        }
        if let Some(index) = strokes_m.iter().position(|s| !s.is_finite()) {
            return Err(IkError::NotFinite {
                field: STROKE_FIELDS[index.min(MAX_ACTUATORS - 1)],
            });
        }
        let saved_parasitic = self.last_parasitic;
        let warm = self.last_fk_pose;
        let result = match self.forward_from(strokes_m, warm) {
            Ok(solution) => Ok(solution),
            Err(error) => {
                self.last_parasitic = self.neutral_parasitic;
                if warm == [0.0; 6] {
                    Err(error)
                } else {
                    self.forward_from(strokes_m, [0.0; 6])
                }
            }
        };
        self.last_parasitic = saved_parasitic;
        if let Ok(solution) = &result {
            self.last_fk_pose = pose_array(&solution.pose);
        }
        result
    }

    fn forward_from(&mut self, strokes_m: &[f64], start: [f64; 6]) -> Result<FkSolution, IkError> {
        let n = self.actuator_count;
        let dofs = dofs(self.mechanism);
        let mut pose = start;
        let mut iterations = 0;
        loop {
            let solution = self.solve(&pose_from_array(&pose), &PoseRate6::default())?;
            let mut residual = SMatrix::<f64, MAX_ACTUATORS, 1>::zeros();
            for i in 0..n {
                residual[i] = solution.stroke_m[i] - strokes_m[i];
            }
            // post4: the warp is no pose's; what must vanish is the rest.
            let warp_m = if self.mechanism == Mechanism::Post4 {
                let norm2: f64 = POST4_WARP.iter().map(|w| w * w).sum();
                let along = (0..4).map(|i| residual[i] * POST4_WARP[i]).sum::<f64>() / norm2;
                for (i, w) in POST4_WARP.iter().enumerate() {
                    residual[i] -= along * w;
                }
                -along
            } else {
                0.0
            };
            let residual_m = residual.amax();
            if residual_m <= FK_TOLERANCE_M {
                return Ok(FkSolution {
                    pose: solution.pose,
                    iterations,
                    condition_number: solution.condition_number,
                    jacobian: solution.jacobian,
                    reachable: solution.is_reachable(),
                    warp_m,
                });
            }
            if iterations >= FK_MAX_ITERATIONS || !residual_m.is_finite() {
                return Err(IkError::FkNotConverged {
                    iterations,
                    residual_m,
                });
            }
            iterations += 1;
            // The square Jacobian padded with the identity outside the n×n block.
            let mut matrix = solution.jacobian;
            for k in n..MAX_ACTUATORS {
                matrix[(k, k)] = 1.0;
            }
            let step = matrix.lu().solve(&residual).ok_or(IkError::Singular {
                condition_number: f64::INFINITY,
            })?;
            for (k, &component) in dofs.iter().enumerate() {
                pose[component] -= step[k];
            }
            // Parasitic components follow from the solve; keep the solved ones as start.
            for component in 0..6 {
                if !dofs.contains(&component) {
                    pose[component] = pose_array(&solution.pose)[component];
                }
            }
        }
    }

    /// The strokes at the neutral pose, m, one per actuator.
    pub fn neutral_strokes_m(&self) -> &[f64] {
        &self.neutral_strokes_m[..self.actuator_count]
    }
}

const STROKE_FIELDS: [&str; MAX_ACTUATORS] = [
    "strokes_m[0]",
    "strokes_m[1]",
    "strokes_m[2]",
    "strokes_m[3]",
    "strokes_m[4]",
    "strokes_m[5]",
];

/// post4: how far (m) a wheel of `[platform]` may be from the car's.
const POST4_CAR_TOLERANCE_M: f64 = 1e-6;

/// post4: the wheels of `[platform]` (its platform joints, in the post order) are the car's
/// on the rig, whose inverse comfort model the stage uses.
fn check_post4_car(params: &efds_config::PlatformParams) -> Result<(), IkError> {
    let car = post4::car().corner_positions_m();
    for (index, (joint, wheel)) in params.platform_joints_m.iter().zip(car).enumerate() {
        let configured = [joint[0], joint[1]];
        if (configured[0] - wheel.0).abs() > POST4_CAR_TOLERANCE_M
            || (configured[1] - wheel.1).abs() > POST4_CAR_TOLERANCE_M
        {
            return Err(IkError::Post4Wheel {
                index,
                configured_m: configured,
                car_m: [wheel.0, wheel.1],
            });
        }
    }
    Ok(())
}

/// The command for a solution.
fn command_from(solution: &IkSolution, reachable: bool) -> ActuatorCommand {
    ActuatorCommand {
        pose: solution.pose,
        rate: solution.rate,
        stroke_m: solution.stroke_m,
        stroke_velocity_m_s: solution.stroke_velocity_m_s,
        condition_number: solution.condition_number,
        actuator_count: solution.actuator_count as u32,
        reachable: u32::from(reachable),
        ..ActuatorCommand::default()
    }
}

fn check_finite(pose: &Pose6, rate: &PoseRate6) -> Result<(), IkError> {
    let fields = [
        (pose.surge_m, "pose.surge_m"),
        (pose.sway_m, "pose.sway_m"),
        (pose.heave_m, "pose.heave_m"),
        (pose.roll_rad, "pose.roll_rad"),
        (pose.pitch_rad, "pose.pitch_rad"),
        (pose.yaw_rad, "pose.yaw_rad"),
        (rate.surge_m_s, "rate.surge_m_s"),
        (rate.sway_m_s, "rate.sway_m_s"),
        (rate.heave_m_s, "rate.heave_m_s"),
        (rate.roll_rad_s, "rate.roll_rad_s"),
        (rate.pitch_rad_s, "rate.pitch_rad_s"),
        (rate.yaw_rad_s, "rate.yaw_rad_s"),
    ];
    match fields.iter().find(|(value, _)| !value.is_finite()) {
        Some(&(_, field)) => Err(IkError::NotFinite { field }),
        None => Ok(()),
    }
}

macro_rules! sigma_range {
    ($matrix:expr) => {{
        let svd = $matrix.try_svd_unordered(false, false, f64::EPSILON, SVD_MAX_ITERATIONS);
        svd.map(|svd| (svd.singular_values.min(), svd.singular_values.max()))
    }};
}

/// σ_max/σ_min of the n×n block of the stroke Jacobian; singular when the ratio is beyond
/// 1/1e-12.
fn condition_number(
    jacobian: &SMatrix<f64, MAX_ACTUATORS, MAX_ACTUATORS>,
    n: usize,
) -> Result<f64, IkError> {
    let range = match n {
        3 => sigma_range!(Matrix3::from(jacobian.fixed_view::<3, 3>(0, 0))),
        4 => sigma_range!(Matrix4::from(jacobian.fixed_view::<4, 4>(0, 0))),
        _ => sigma_range!(*jacobian),
    };
    let (sigma_min, sigma_max) = range.ok_or(IkError::Singular {
        condition_number: f64::INFINITY,
    })?;
    if !(sigma_max.is_finite() && sigma_min > SINGULAR_SIGMA_RATIO * sigma_max) {
        return Err(IkError::Singular {
            condition_number: sigma_max / sigma_min,
        });
    }
    Ok(sigma_max / sigma_min)
}

#[cfg(test)]
mod tests;
