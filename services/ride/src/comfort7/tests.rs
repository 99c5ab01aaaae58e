use super::*;
use crate::quarter_car::QuarterCarParams;
use crate::road::SinusoidalObstacle;
use crate::surface::FlatRoad;
use nalgebra::{SMatrix, SymmetricEigen};

const DT_S: f64 = 0.001;

#[test]
fn at_rest_the_car_is_in_static_balance_at_the_printed_heights() {
    let params = ComfortParams::default();
    let mut model = ComfortModel::new(params);
    for a in model.acceleration() {
        assert!(a.abs() < 1e-9, "{:?}", model.acceleration());
    }
    // The tyres carry the whole car, split front/rear by the lever rule.
    let g = GRAVITY_M_S2;
    let tyres = model.tyre_force_n();
    let total = tyres.iter().sum::<f64>();
    let car_weight = (params.body_mass_kg + 4.0 * params.wheel_mass_kg) * g;
    assert!((total - car_weight).abs() < 1e-6, "{total} vs {car_weight}");
    let front = tyres[0] + tyres[2];
    let expected_front = params.body_mass_kg * g * params.cg_to_rear_axle_m / params.wheelbase_m()
        + 2.0 * params.wheel_mass_kg * g;
    assert!(
        (front - expected_front).abs() < 1e-6,
        "{front} vs {expected_front}"
    );
    println!("tyre loads at rest {tyres:?} N, total {total:.3} N");
    // And it stays there: 5 s on a flat road.
    for k in 0..5000 {
        model.step(&FlatRoad, 10.0 * k as f64 * DT_S, 10.0, DT_S);
    }
    assert!(
        model.heave_m().abs() < 1e-12
            && model.roll_rad().abs() < 1e-12
            && model.pitch_rad().abs() < 1e-12
    );
    let seat = model.seat();
    assert!(seat.displacement_m.abs() < 1e-12 && seat.acceleration_m_s2.abs() < 1e-9);
}

/// Pitch, roll and heave while the car drives over `bump` at `speed_m_s`, from 0 m, until
/// the rear wheels reach it.
fn drive_over(
    bump: SinusoidalObstacle,
    speed_m_s: f64,
    duration_s: f64,
) -> Vec<(f64, f64, f64, f64)> {
    let mut model = ComfortModel::new(ComfortParams::default());
    let steps = (duration_s / DT_S) as usize;
    (0..steps)
        .map(|k| {
            let t = k as f64 * DT_S;
            model.step(&bump, speed_m_s * t, speed_m_s, DT_S);
            (
                t + DT_S,
                model.heave_m(),
                model.roll_rad(),
                model.pitch_rad(),
            )
        })
        .collect()
}

#[test]
fn a_bump_under_the_front_wheels_raises_the_nose_first() {
    let params = ComfortParams::default();
    let speed = 10.0;
    let bump = SinusoidalObstacle::new(0.05, 1.0, 5.0).unwrap();
    // The front wheels reach the bump at 0.5 s, the rear at (5 + 2.34)/10 = 0.734 s.
    let rear_arrival_s = (5.0 + params.wheelbase_m()) / speed;
    let trace = drive_over(bump, speed, 2.0);
    let first_motion = trace
        .iter()
        .find(|(_, _, _, pitch)| pitch.abs() > 1e-5)
        .unwrap();
    println!(
        "first pitch motion at {:.3} s: {:.3e} rad",
        first_motion.0, first_motion.3
    );
    assert!(first_motion.0 > 0.5 && first_motion.0 < rear_arrival_s);
    // Nose up is negative pitch (docs/models.md §0).
    assert!(first_motion.3 < 0.0, "{first_motion:?}");
    let before_rear: Vec<_> = trace.iter().filter(|r| r.0 <= rear_arrival_s).collect();
    let most_nose_up = before_rear.iter().map(|r| r.3).fold(0.0, f64::min);
    let most_nose_down = before_rear.iter().map(|r| r.3).fold(0.0, f64::max);
    assert!(
        most_nose_up < -1e-3 && most_nose_down.abs() < 1e-9,
        "{most_nose_up} {most_nose_down}"
    );
    // The body rises, does not roll; when the rear wheels ride up the nose goes down.
    assert!(before_rear.iter().map(|r| r.1).fold(0.0, f64::max) > 1e-3);
    assert!(trace.iter().all(|r| r.2.abs() < 1e-12));
    assert!(trace.iter().map(|r| r.3).fold(0.0, f64::max) > 1e-3);
}

#[test]
fn a_bump_under_the_left_wheels_rolls_the_right_side_down() {
    let bump = SinusoidalObstacle {
        on_right: false,
        ..SinusoidalObstacle::new(0.05, 1.0, 5.0).unwrap()
    };
    let trace = drive_over(bump, 10.0, 1.0);
    let first_roll = trace.iter().find(|r| r.2.abs() > 1e-5).unwrap();
    // The left side up is the right side down: positive roll.
    assert!(first_roll.2 > 0.0, "{first_roll:?}");
}

/// ∂(acceleration)/∂(position) at rest, by central differences of the model's own
/// equations, made symmetric by the mass matrix: S = M^½·(−∂a/∂q)·M^−½, whose eigenvalues
/// are the squared undamped natural angular frequencies.
fn mass_normalised_stiffness(params: ComfortParams) -> SMatrix<f64, 7, 7> {
    let model = ComfortModel::new(ComfortParams {
        damper_n_s_m: 0.0,
        ..params
    });
    let rest = *model.state();
    let h = 1e-6;
    let mut jacobian = SMatrix::<f64, 7, 7>::zeros();
    for j in 0..7 {
        let (mut plus, mut minus) = (rest, rest);
        plus.position[j] += h;
        minus.position[j] -= h;
        let (a_plus, a_minus) = (
            model.derivative(&plus, [0.0; 4]).velocity,
            model.derivative(&minus, [0.0; 4]).velocity,
        );
        for i in 0..7 {
            jacobian[(i, j)] = -(a_plus[i] - a_minus[i]) / (2.0 * h);
        }
    }
    let inertia = [
        params.body_mass_kg,
        params.roll_inertia_kg_m2,
        params.pitch_inertia_kg_m2,
        params.wheel_mass_kg,
        params.wheel_mass_kg,
        params.wheel_mass_kg,
        params.wheel_mass_kg,
    ];
    SMatrix::<f64, 7, 7>::from_fn(|i, j| jacobian[(i, j)] * inertia[i].sqrt() / inertia[j].sqrt())
}

fn natural_frequencies_hz(params: ComfortParams) -> Vec<f64> {
    let stiffness = mass_normalised_stiffness(params);
    let asymmetry = (stiffness - stiffness.transpose()).abs().max();
    // A conservative spring system has a symmetric stiffness: the lever arms are consistent.
    assert!(
        asymmetry < 1e-3 * stiffness.abs().max(),
        "asymmetry {asymmetry}"
    );
    let eigen = SymmetricEigen::new(0.5 * (stiffness + stiffness.transpose()));
    let mut hz: Vec<f64> = eigen
        .eigenvalues
        .iter()
        .map(|w2| w2.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
        .collect();
    hz.sort_by(f64::total_cmp);
    hz
}

#[test]
fn a_symmetric_car_has_the_heave_pitch_roll_and_warp_modes_of_three_quarter_cars() {
    // With l_v = l_h the modes decouple exactly: heave, pitch and roll are quarter cars
    // with the body mass m_v/4, θ_yy/(4·l²), θ_xx/S_v² on each corner (and the wheel hop
    // of each); the warp mode (wheels 1, 4 against 2, 3) moves no body: sqrt((k_A+k_R)/m_R).
    let params = ComfortParams {
        cg_to_front_axle_m: 1.17,
        cg_to_rear_axle_m: 1.17,
        ..ComfortParams::default()
    };
    let corner_car = |body_mass_kg: f64| {
        QuarterCarParams {
            body_mass_kg,
            wheel_mass_kg: params.wheel_mass_kg,
            spring_n_m: params.spring_n_m,
            damper_n_s_m: 0.0,
            tyre_n_m: params.tyre_n_m,
        }
        .undamped_natural_frequencies_hz()
    };
    let l = params.cg_to_front_axle_m;
    let mut expected: Vec<f64> = [
        corner_car(params.body_mass_kg / 4.0),
        corner_car(params.pitch_inertia_kg_m2 / (4.0 * l * l)),
        corner_car(params.roll_inertia_kg_m2 / params.track_width_m.powi(2)),
    ]
    .concat();
    expected.push(
        ((params.spring_n_m + params.tyre_n_m) / params.wheel_mass_kg).sqrt()
            / (2.0 * std::f64::consts::PI),
    );
    expected.sort_by(f64::total_cmp);
    let model = natural_frequencies_hz(params);
    println!("model {model:.4?}\nclosed form {expected:.4?}");
    for (m, e) in model.iter().zip(&expected) {
        assert!((m / e - 1.0).abs() < 1e-4, "{m} vs {e}");
    }
}

#[test]
fn the_default_car_has_the_bounce_pitch_and_roll_frequencies_of_its_ride_rates() {
    // The classic bounce–pitch pair (Gillespie, Fundamentals of Vehicle Dynamics, ch. 5)
    // with the ride rate K = k_A·k_R/(k_A + k_R) per wheel; it neglects the wheel mass, so
    // agreement within 2 %.
    let p = ComfortParams::default();
    let ride_rate = p.spring_n_m * p.tyre_n_m / (p.spring_n_m + p.tyre_n_m);
    let axle = 2.0 * ride_rate;
    let (b, c) = (p.cg_to_front_axle_m, p.cg_to_rear_axle_m);
    let alpha = 2.0 * axle / p.body_mass_kg;
    let beta = (axle * c - axle * b) / p.body_mass_kg;
    let gamma = axle * (b * b + c * c) / p.pitch_inertia_kg_m2;
    let root = ((alpha - gamma).powi(2) / 4.0
        + beta * beta * p.body_mass_kg / p.pitch_inertia_kg_m2)
        .sqrt();
    let hz = |w2: f64| w2.sqrt() / (2.0 * std::f64::consts::PI);
    let bounce_pitch = [
        hz((alpha + gamma) / 2.0 - root),
        hz((alpha + gamma) / 2.0 + root),
    ];
    let roll = hz(4.0 * ride_rate * (p.track_width_m / 2.0).powi(2) / p.roll_inertia_kg_m2);
    let mut expected = vec![bounce_pitch[0], bounce_pitch[1], roll];
    expected.sort_by(f64::total_cmp);
    let model = natural_frequencies_hz(p);
    println!(
        "body modes: model {:.4?}, ride-rate closed form {expected:.4?}; wheel modes {:.3?}",
        &model[..3],
        &model[3..]
    );
    for (m, e) in model[..3].iter().zip(&expected) {
        assert!((m / e - 1.0).abs() < 0.02, "{m} vs {e}");
    }
    // The wheel modes lie near sqrt((k_A + k_R)/m_R).
    let hop = hz((p.spring_n_m + p.tyre_n_m) / p.wheel_mass_kg);
    for m in &model[3..] {
        assert!((m / hop - 1.0).abs() < 0.05, "{m} vs {hop}");
    }
}

#[test]
fn free_motion_loses_energy_and_settles() {
    let params = ComfortParams::default();
    let mut model = ComfortModel::new(params);
    let rest = *model.state();
    let mut start = rest;
    start.position[0] += 0.03;
    start.position[1] += 0.02;
    start.position[2] -= 0.015;
    start.velocity[3] = 0.2;
    model.set_state(start);
    let energy = |model: &ComfortModel| {
        let s = model.state();
        let p = model.params();
        let inertia = [
            p.body_mass_kg,
            p.roll_inertia_kg_m2,
            p.pitch_inertia_kg_m2,
            p.wheel_mass_kg,
            p.wheel_mass_kg,
            p.wheel_mass_kg,
            p.wheel_mass_kg,
        ];
        let kinetic: f64 = (0..7)
            .map(|i| 0.5 * inertia[i] * s.velocity[i].powi(2))
            .sum();
        let gravity = GRAVITY_M_S2
            * (p.body_mass_kg * s.position[0]
                + p.wheel_mass_kg * s.position[3..].iter().sum::<f64>());
        let mut springs = 0.0;
        for i in 0..4 {
            let (r_x, r_y) = model.corners_m[i];
            let z_a = s.position[0] - s.position[2].sin() * r_x
                + s.position[1].sin() * s.position[2].cos() * r_y;
            let spring = model.spring_free_length_m[i] - (z_a - s.position[3 + i]);
            let tyre = (model.tyre_free_length_m[i] - s.position[3 + i]).max(0.0);
            springs += 0.5 * p.spring_n_m * spring * spring + 0.5 * p.tyre_n_m * tyre * tyre;
        }
        kinetic + gravity + springs
    };
    let mut previous = energy(&model);
    let initial = previous;
    for _ in 0..5000 {
        model.step_with_road([0.0; 4], [0.0; 4], [0.0; 4], DT_S);
        let now = energy(&model);
        assert!(now <= previous + 1e-6, "energy rose: {previous} → {now}");
        previous = now;
    }
    let rest_energy = {
        let mut at_rest = model.clone();
        at_rest.set_state(rest);
        energy(&at_rest)
    };
    println!(
        "energy above rest: {:.3} J → {:.3e} J after 5 s",
        initial - rest_energy,
        previous - rest_energy
    );
    assert!(previous - rest_energy < 1e-6 * (initial - rest_energy));
}

#[test]
fn the_rear_wheels_sample_the_road_one_wheelbase_behind() {
    let model = ComfortModel::new(ComfortParams::default());
    let bump = SinusoidalObstacle::new(0.1, 1.0, 10.0).unwrap();
    let wheelbase = model.params().wheelbase_m();
    let at_front = model.road_under_wheels_m(&bump, 10.5);
    let at_rear = model.road_under_wheels_m(&bump, 10.5 + wheelbase);
    assert!((at_front[0] - 0.1).abs() < 1e-12 && (at_front[2] - 0.1).abs() < 1e-12);
    assert!(at_front[1] == 0.0 && at_front[3] == 0.0);
    assert!((at_rear[1] - 0.1).abs() < 1e-12 && (at_rear[3] - 0.1).abs() < 1e-12);
}
