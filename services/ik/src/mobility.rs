//! The mobility (degrees of freedom) of a parallel mechanism, eq. 3.2 of the dissertation:
//! `M = 6·m − Σ_{i=1..5} i·C_i`, with m moving rigid bodies and C_i joints that impose i
//! constraints (a joint with f degrees of freedom imposes 6 − f).

use efds_config::platform::Mechanism;

/// A mechanism's bodies and joints, counted as the dissertation does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JointInventory {
    /// Moving rigid bodies m.
    pub bodies: u32,
    /// `constraints[i − 1]` = C_i, joints imposing i constraints (i = 1..5).
    pub constraints: [u32; 5],
}

/// `M = 6·m − Σ i·C_i` (eq. 3.2); negative for an overconstrained count.
pub fn mobility(inventory: &JointInventory) -> i64 {
    let sum: i64 = inventory
        .constraints
        .iter()
        .enumerate()
        .map(|(index, &count)| (index as i64 + 1) * i64::from(count))
        .sum();
    6 * i64::from(inventory.bodies) - sum
}

/// The inventory of each mechanism as the dissertation counts it: PSU 3 DOF eq. 3.4
/// (m = 8, C5 = 4, C4 = 4, C3 = 3); SPU 3 DOF "the same number and type of joints" as
/// the PSU; RPS eq. 3.7 (m = 7, C5 = 6, C3 = 3); 4 DOF eq. 3.9 (m = 10, C5 = 5, C4 = 4,
/// C3 = 5). stewart6 (not in the dissertation) counted as a 6-UPS hexapod: platform + 6×2
/// leg bodies = 13, 6 prismatic (C5), 6 universal (C4), 6 spherical (C3). post4 (not a
/// mechanism the dissertation counts): the car body and four posts, m = 5, the four
/// prismatic posts (C5); the wheels stand on the posts through the tyres and the suspension,
/// which are compliant, not joints: M = 10, i.e. the posts set the body's heave, roll and pitch
/// only through the springs and the body keeps surge, sway and yaw (held by the rig's wheel
/// stops, not by the posts).
pub fn inventory(mechanism: Mechanism) -> JointInventory {
    let (bodies, constraints) = match mechanism {
        Mechanism::Psu3 | Mechanism::Spu3 => (8, [0, 0, 3, 4, 4]),
        Mechanism::Rps3 => (7, [0, 0, 3, 0, 6]),
        Mechanism::Spu4 => (10, [0, 0, 5, 4, 5]),
        Mechanism::Stewart6 => (13, [0, 0, 6, 6, 6]),
        Mechanism::Post4 => (5, [0, 0, 0, 0, 4]),
    };
    JointInventory {
        bodies,
        constraints,
    }
}
