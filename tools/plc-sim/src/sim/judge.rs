//! The judge: sequence, kinematics (speed, acceleration, tilt, tilt rate), mode jumps,
//! leaving a stop, origin time; and the parking and state changes it triggers.

use super::*;

impl PlcSim {
    /// Sequence check: counts gaps (admitted), repeats and steps back (not admitted,
    /// unless the link was silent for the comm timeout: then it is a restart).
    pub(super) fn sequence_admits(&mut self, setpoint: &Setpoint) -> bool {
        let Some(sequence) = setpoint.sequence else {
            return true;
        };
        let Some((last, last_step)) = self.last_sequence else {
            self.last_sequence = Some((sequence, self.steps));
            return true;
        };
        let delta = sequence.wrapping_sub(last);
        let link_was_silent = self.steps - last_step >= self.comm_timeout_steps;
        let error = match delta {
            1 => None,
            0 => Some(SequenceError::Repeat),
            d if d > u32::MAX / 2 => Some(SequenceError::Backwards),
            _ => Some(SequenceError::Gap),
        };
        match error {
            Some(SequenceError::Repeat | SequenceError::Backwards) if link_was_silent => {
                self.counters.restarts += 1;
            }
            Some(kind) => {
                if let Some(count) = self.counters.sequence.get_mut(kind.index()) {
                    *count += 1;
                }
                if kind == SequenceError::Gap {
                    self.counters.missing += u64::from(delta - 1);
                } else {
                    return false;
                }
            }
            None => {}
        }
        self.last_sequence = Some((sequence, self.steps));
        true
    }

    pub(super) fn judge_and_obey(&mut self, setpoint: &Setpoint) -> Disposition {
        let n = self.settings.actuator_count;
        if setpoint.reserved_nonzero {
            self.violation(setpoint, ViolationKind::Reserved, None, 1.0, None);
        }
        let count_matches = usize::from(setpoint.actuator_count) == n;
        if !count_matches {
            self.violation(
                setpoint,
                ViolationKind::ActuatorCount,
                None,
                f64::from(setpoint.actuator_count),
                Some(n as f64),
            );
        }
        match setpoint.mode {
            Mode::Active => self.obey_active(setpoint, count_matches),
            Mode::Hold => {
                self.history.clear();
                match self.state {
                    State::EStop => {
                        return self.refuse_in_stop(setpoint, Mode::Hold);
                    }
                    State::Parked | State::Off | State::Fault => {}
                    State::Active | State::Parking => {
                        if !(self.state == State::Active && self.holding) {
                            for (target, actuator) in self.target_m.iter_mut().zip(self.actuators) {
                                *target = actuator.stroke_m;
                            }
                        }
                        self.holding = true;
                        self.set_state(State::Active);
                    }
                }
                Disposition::Accepted
            }
            Mode::Park => {
                // Only the reset leaves an e-stop or a fault: a host that parks instead
                // would release it by itself.
                if matches!(self.state, State::EStop | State::Fault) {
                    return self.refuse_in_stop(setpoint, Mode::Park);
                }
                if self.state == State::Active && self.ignoring_park() {
                    // The ignore-park test event: a PLC that holds where it is.
                    self.history.clear();
                    if !self.holding {
                        for (target, actuator) in self.target_m.iter_mut().zip(self.actuators) {
                            *target = actuator.stroke_m;
                        }
                    }
                    self.holding = true;
                    return Disposition::Accepted;
                }
                if !matches!(self.state, State::Parked | State::Parking) {
                    self.start_parking(ParkCause::ParkCommand);
                }
                Disposition::Accepted
            }
            Mode::Reset => {
                // Leave e-stop or fault and stay still: parked at the middle, else off
                // (drives held) until a park or an active setpoint from here.
                if matches!(self.state, State::EStop | State::Fault) {
                    self.history.clear();
                    self.holding = false;
                    for actuator in self.actuators.iter_mut() {
                        actuator.velocity_m_s = 0.0;
                    }
                    self.fault_bits &= !fault_bits::DRIVE_FAULT;
                    let parked = self.at_middle();
                    self.set_state(if parked { State::Parked } else { State::Off });
                }
                Disposition::Accepted
            }
            Mode::EStop => {
                self.history.clear();
                self.holding = false;
                for actuator in self.actuators.iter_mut() {
                    actuator.velocity_m_s = 0.0;
                }
                self.set_state(State::EStop);
                Disposition::Accepted
            }
        }
    }

    pub(super) fn obey_active(&mut self, setpoint: &Setpoint, count_matches: bool) -> Disposition {
        let n = self.settings.actuator_count;
        let refuse = |sim: &mut Self| {
            sim.fault_bits |= fault_bits::SETPOINT_REFUSED;
            Disposition::Dropped
        };
        if !count_matches {
            return refuse(self);
        }
        // After parking by itself on the comm timeout, a PLC must not be driven again
        // until the host has acknowledged with park: the host's setpoints may come from
        // wherever its path was, far from where the PLC parked to. (The bare format has no
        // park to acknowledge with: there the next setpoint resumes, judged for a jump.)
        if self.fault_bits & (fault_bits::COMM_TIMEOUT | fault_bits::POWERED_UP) != 0
            && self.settings.format == WireFormat::V1
        {
            self.counters.refused_after_timeout += 1;
            return refuse(self);
        }
        if matches!(self.state, State::EStop | State::Fault) {
            self.refuse_in_stop(setpoint, Mode::Active);
            return refuse(self);
        }
        let half_unit_m = 0.5 * UNIT_M;
        let low_m = self.settings.stroke_min_m - half_unit_m;
        let high_m = self.settings.stroke_max_m + half_unit_m;
        for index in 0..n {
            let stroke_m = setpoint.stroke_m(index);
            if !(low_m..=high_m).contains(&stroke_m) {
                let limit_m = if stroke_m < low_m {
                    self.settings.stroke_min_m
                } else {
                    self.settings.stroke_max_m
                };
                self.violation(
                    setpoint,
                    ViolationKind::StrokeRange,
                    Some(index),
                    stroke_m,
                    Some(limit_m),
                );
                return refuse(self);
            }
        }
        let mut stroke_m = [0.0; SLOTS];
        for (index, value) in stroke_m.iter_mut().enumerate().take(n) {
            *value = setpoint.stroke_m(index);
        }
        let following = self.state == State::Active && !self.holding;
        if following {
            self.push_and_check_kinematics(setpoint, stroke_m);
        } else {
            self.check_mode_jump(setpoint, &stroke_m);
            self.history.clear();
            let tilt_rad = self.tilt_of(&stroke_m);
            self.history.push(Sample {
                t_ns: 0,
                sequence: setpoint.sequence,
                t_origin_ns: setpoint.t_origin_ns,
                stroke_m,
                tilt_rad,
                step: self.steps,
            });
        }
        self.target_m = stroke_m;
        self.holding = false;
        self.fault_bits &= !fault_bits::SETPOINT_REFUSED;
        self.set_state(State::Active);
        Disposition::Accepted
    }

    pub(super) fn tilt_of(&mut self, stroke_m: &[f64; SLOTS]) -> Option<(f64, f64)> {
        let attitude = self.attitude.as_mut()?;
        attitude.roll_pitch(stroke_m)
    }

    /// Tilt of the newest active setpoint, and the roll and pitch rates over the
    /// acceleration half-window (so the 0.01 mm quantisation does not swamp them), by the
    /// judge's own kinematics.
    pub(super) fn check_tilt(&mut self, setpoint: &Setpoint) {
        let Some(newest) = self.history.back(0).copied() else {
            return;
        };
        let Some((roll, pitch)) = newest.tilt_rad else {
            return;
        };
        let params = &self.settings.params;
        let relative = 1.0 + params.limit_tolerance_ratio;
        let tilt_limit_rad = params.max_tilt_deg.to_radians() * relative + TILT_QUANTUM_RAD;
        let rate_limit_deg_s = params.max_tilt_rate_deg_s;
        let tilt = roll.abs().max(pitch.abs());
        if tilt > tilt_limit_rad {
            self.fault_bits |= fault_bits::LIMIT_VIOLATION;
            self.violation(
                setpoint,
                ViolationKind::Tilt,
                None,
                tilt,
                Some(tilt_limit_rad),
            );
        }
        let half = self.acceleration_half_window;
        let Some(older) = self.history.back(half).copied() else {
            return;
        };
        let (Some((roll0, pitch0)), true) = (older.tilt_rad, newest.t_ns > older.t_ns) else {
            return;
        };
        let window_s = (newest.t_ns - older.t_ns) as f64 * 1e-9;
        let rate_limit_rad_s =
            rate_limit_deg_s.to_radians() * relative + 2.0 * TILT_QUANTUM_RAD / window_s;
        let rate = ((roll - roll0) / window_s)
            .abs()
            .max(((pitch - pitch0) / window_s).abs());
        if rate > rate_limit_rad_s {
            self.fault_bits |= fault_bits::LIMIT_VIOLATION;
            self.violation(
                setpoint,
                ViolationKind::TiltRate,
                None,
                rate,
                Some(rate_limit_rad_s),
            );
        }
    }

    /// A datagram other than e-stop or reset while in e-stop or fault: refused. It is a
    /// violation (`e-stop-exit`) unless the PLC entered the state by itself less than one
    /// communication timeout ago: the host learns of the PLC's own e-stop or fault only
    /// from the next status datagrams, and until then goes on with what it sent.
    pub(super) fn refuse_in_stop(&mut self, setpoint: &Setpoint, mode: Mode) -> Disposition {
        if self.steps < self.own_stop_grace_until_step {
            self.counters.refused_in_own_stop += 1;
        } else {
            self.violation(
                setpoint,
                ViolationKind::EStopExit,
                None,
                f64::from(mode.word()),
                None,
            );
        }
        Disposition::Dropped
    }

    pub(super) fn check_mode_jump(&mut self, setpoint: &Setpoint, stroke_m: &[f64; SLOTS]) {
        let worst = self
            .actuators
            .iter()
            .zip(stroke_m)
            .take(self.settings.actuator_count)
            .map(|(actuator, target_m)| (target_m - actuator.stroke_m).abs())
            .enumerate()
            .fold((0, 0.0_f64), |best, (index, distance_m)| {
                if distance_m > best.1 {
                    (index, distance_m)
                } else {
                    best
                }
            });
        let tolerance_m = self.settings.params.mode_change_tolerance_m;
        if worst.1 > tolerance_m {
            self.fault_bits |= fault_bits::LIMIT_VIOLATION;
            self.violation(
                setpoint,
                ViolationKind::ModeJump,
                Some(worst.0),
                worst.1,
                Some(tolerance_m),
            );
        }
    }

    /// The time from the previous sample to this setpoint by the configured time base, ns.
    pub(super) fn interval_ns(&self, previous: &Sample, setpoint: &Setpoint) -> u64 {
        if self.settings.params.time_base == JudgeTimeBase::Origin {
            if let (Some(now_ns), Some(before_ns)) = (setpoint.t_origin_ns, previous.t_origin_ns) {
                if now_ns > before_ns {
                    return now_ns - before_ns;
                }
            }
        }
        let datagrams = match (setpoint.sequence, previous.sequence) {
            (Some(now), Some(before)) => {
                let delta = now.wrapping_sub(before);
                if delta == 0 || delta > u32::MAX / 2 {
                    1
                } else {
                    u64::from(delta)
                }
            }
            _ => 1,
        };
        self.settings.nominal_period_ns.saturating_mul(datagrams)
    }

    pub(super) fn push_and_check_kinematics(
        &mut self,
        setpoint: &Setpoint,
        stroke_m: [f64; SLOTS],
    ) {
        let Some(previous) = self.history.back(0).copied() else {
            let tilt_rad = self.tilt_of(&stroke_m);
            self.history.push(Sample {
                t_ns: 0,
                sequence: setpoint.sequence,
                t_origin_ns: setpoint.t_origin_ns,
                stroke_m,
                tilt_rad,
                step: self.steps,
            });
            return;
        };
        if let (Some(now_ns), Some(before_ns)) = (setpoint.t_origin_ns, previous.t_origin_ns) {
            if now_ns < before_ns {
                let interval_s = -((before_ns - now_ns) as f64 * 1e-9);
                self.violation(
                    setpoint,
                    ViolationKind::OriginTime,
                    None,
                    interval_s,
                    Some(0.0),
                );
            }
        }
        let interval_ns = self.interval_ns(&previous, setpoint);
        let tilt_rad = self.tilt_of(&stroke_m);
        self.check_receive_speed(setpoint, &stroke_m);
        self.history.push(Sample {
            t_ns: previous.t_ns.saturating_add(interval_ns),
            sequence: setpoint.sequence,
            t_origin_ns: setpoint.t_origin_ns,
            stroke_m,
            tilt_rad,
            step: self.steps,
        });
        let n = self.settings.actuator_count;
        let relative = 1.0 + self.settings.params.limit_tolerance_ratio;
        let max_speed_m_s = self.settings.params.max_speed_m_s;
        let max_acceleration_m_s2 = self.settings.params.max_acceleration_m_s2;

        // Speed: two roundings of at most half a unit each.
        let dt_s = interval_ns as f64 * 1e-9;
        let speed_limit_m_s = max_speed_m_s * relative + UNIT_M / dt_s;
        let speeds = stroke_m
            .iter()
            .zip(previous.stroke_m)
            .map(|(now_m, before_m)| (now_m - before_m) / dt_s);
        if let Some((index, speed_m_s)) = worst_above(speeds.take(n), speed_limit_m_s) {
            self.fault_bits |= fault_bits::LIMIT_VIOLATION;
            self.violation(
                setpoint,
                ViolationKind::Speed,
                Some(index),
                speed_m_s,
                Some(speed_limit_m_s),
            );
        }

        self.check_tilt(setpoint);

        // Acceleration: the second difference over two half-windows, whose rounding
        // error is at most one unit per half-window speed.
        let half = self.acceleration_half_window;
        let (Some(newest), Some(middle), Some(oldest)) = (
            self.history.back(0).copied(),
            self.history.back(half).copied(),
            self.history.back(2 * half).copied(),
        ) else {
            return;
        };
        let late_s = (newest.t_ns - middle.t_ns) as f64 * 1e-9;
        let early_s = (middle.t_ns - oldest.t_ns) as f64 * 1e-9;
        let centre_s = 0.5 * (late_s + early_s);
        let acceleration_limit_m_s2 =
            max_acceleration_m_s2 * relative + UNIT_M * (1.0 / late_s + 1.0 / early_s) / centre_s;
        let accelerations = (0..n).map(|index| {
            let x2 = newest.stroke_m.get(index).copied().unwrap_or(0.0);
            let x1 = middle.stroke_m.get(index).copied().unwrap_or(0.0);
            let x0 = oldest.stroke_m.get(index).copied().unwrap_or(0.0);
            ((x2 - x1) / late_s - (x1 - x0) / early_s) / centre_s
        });
        if let Some((index, acceleration_m_s2)) =
            worst_above(accelerations, acceleration_limit_m_s2)
        {
            self.fault_bits |= fault_bits::LIMIT_VIOLATION;
            self.violation(
                setpoint,
                ViolationKind::Acceleration,
                Some(index),
                acceleration_m_s2,
                Some(acceleration_limit_m_s2),
            );
        }
    }

    /// The stream judged on the PLC's own clock: the new strokes must be within reach of
    /// each setpoint still in the history at the speed limit over the time between their
    /// arrivals (whole steps), plus one step (the arrivals' resolution) and
    /// `plc_sim.receive_jitter_ms` (the host's and the network's scheduling), plus two
    /// roundings. A burst (several setpoints arriving within a step or two) breaks it from
    /// a few datagrams back, however the origin stamps are spaced.
    pub(super) fn check_receive_speed(&mut self, setpoint: &Setpoint, stroke_m: &[f64; SLOTS]) {
        let n = self.settings.actuator_count;
        let relative = 1.0 + self.settings.params.limit_tolerance_ratio;
        let speed_m_s = self.settings.params.max_speed_m_s * relative;
        let jitter_s = self.settings.params.receive_jitter_ms * 1e-3;
        let step_s = STEP_NS as f64 * 1e-9;
        let mut worst: Option<(usize, f64, f64)> = None;
        for age in 0..RECEIVE_REACH_DEPTH {
            let Some(before) = self.history.back(age).copied() else {
                break;
            };
            let elapsed_s = self.steps.saturating_sub(before.step) as f64 * step_s;
            let window_s = elapsed_s + step_s + jitter_s;
            let allowed_m = speed_m_s * window_s + 2.0 * UNIT_M;
            for index in 0..n {
                let moved_m = (stroke_m[index] - before.stroke_m[index]).abs();
                if moved_m > allowed_m && worst.is_none_or(|(_, m, _)| moved_m / window_s > m) {
                    worst = Some((index, moved_m / window_s, allowed_m / window_s));
                }
            }
        }
        if let Some((index, value, limit)) = worst {
            self.fault_bits |= fault_bits::LIMIT_VIOLATION;
            self.violation(
                setpoint,
                ViolationKind::ReceiveSpeed,
                Some(index),
                value,
                Some(limit),
            );
        }
    }

    pub(super) fn start_parking(&mut self, cause: ParkCause) {
        let n = self.settings.actuator_count;
        let middle_m = self.middle_m;
        let (start_offset_m, start_speed_m_s) = self.actuators.iter().take(n).fold(
            (0.0_f64, 0.0_f64),
            |(offset_m, speed_m_s), actuator| {
                (
                    offset_m.max((actuator.stroke_m - middle_m).abs()),
                    speed_m_s.max(actuator.velocity_m_s.abs()),
                )
            },
        );
        self.last_parking = Some(ParkingRecord {
            cause,
            started_s: self.sim_time_s(),
            last_accepted_before_s: self.last_accepted_step as f64 * STEP_NS as f64 * 1e-9,
            start_offset_m,
            start_speed_m_s,
            parked_s: None,
        });
        self.history.clear();
        self.holding = false;
        self.set_state(State::Parking);
    }

    pub(super) fn set_state(&mut self, state: State) {
        if state != self.state {
            self.counters.state_changes += 1;
            self.state = state;
        }
    }

    pub(super) fn violation(
        &mut self,
        setpoint: &Setpoint,
        kind: ViolationKind,
        actuator: Option<usize>,
        value: f64,
        limit: Option<f64>,
    ) {
        if let Some(count) = self.counters.violations.get_mut(kind.index()) {
            *count += 1;
        }
        if self.first_violations.len() < FIRST_VIOLATIONS_KEPT {
            self.first_violations.push(Violation {
                datagram: self.counters.received,
                sequence: setpoint.sequence,
                kind,
                sim_time_s: self.sim_time_s(),
                actuator,
                value,
                limit,
            });
        }
    }
}

/// The index and value of the element with the largest magnitude above `limit`, if any.
/// How many earlier setpoints the receive-time speed check compares with (at most the
/// history's capacity).
pub(super) const RECEIVE_REACH_DEPTH: usize = 64;

fn worst_above(values: impl Iterator<Item = f64>, limit: f64) -> Option<(usize, f64)> {
    values
        .enumerate()
        .filter(|(_, value)| value.abs() > limit)
        .fold(
            None,
            |worst: Option<(usize, f64)>, (index, value)| match worst {
                Some((_, best)) if best.abs() >= value.abs() => worst,
                _ => Some((index, value)),
            },
        )
}
