//! One row per control step for `waddington sim` traces (SI units; the pad columns are the 3D
//! force whatever the tactile mode; `ball_theta` is unwrapped, so turns can be counted).

use crate::env::State;

pub const TRACE_COLUMNS: [&str; 25] = [
    "t",
    "ball_x",
    "ball_z",
    "ball_theta",
    "ball_vx",
    "ball_vz",
    "ball_wy",
    "palm_z",
    "q1_index",
    "q2_index",
    "q1_middle",
    "q2_middle",
    "q1_thumb",
    "q2_thumb",
    "pad_index_t1",
    "pad_index_t2",
    "pad_index_n",
    "pad_middle_t1",
    "pad_middle_t2",
    "pad_middle_n",
    "pad_thumb_t1",
    "pad_thumb_t2",
    "pad_thumb_n",
    "reward_rot",
    "reward_lift",
];

/// Columns `waddington sim` appends to each trace row: the size of the contact force on the
/// ball from the palm, the proximal links, the distal links (pads included) and the floor (N),
/// and the ball's deepest overlap with anything (mm): what tells a grasp from a bat, and whether
/// a bat is physically sound (overlaps of a millimetre or less).
pub const CONTACT_COLUMNS: [&str; 5] = ["ball_from_palm_n", "ball_from_proximal_n", "ball_from_distal_n", "ball_from_floor_n", "ball_penetration_mm"];

impl crate::sensing::BallContacts {
    /// The values in [`CONTACT_COLUMNS`] order.
    pub fn trace_values(&self) -> [f64; 5] {
        [self.from_palm_n, self.from_proximal_n, self.from_distal_n, self.from_floor_n, 1e3 * self.penetration_m]
    }
}

impl State {
    /// The values in [`TRACE_COLUMNS`] order; the reward parts are c_R·ω_y and −c_L·κ·|z_b − z_d|.
    pub fn trace_values(&self, c_r: f64, c_l: f64) -> [f64; 25] {
        let b = &self.ball;
        let q = &self.joint_pos;
        let p = &self.pads;
        [
            self.t_s,
            b.x_m,
            b.z_m,
            b.theta_rad,
            b.vx_m_s,
            b.vz_m_s,
            b.wy_rad_s,
            self.palm_z_m,
            q[1],
            q[2],
            q[3],
            q[4],
            q[5],
            q[6],
            p[0].t1,
            p[0].t2,
            p[0].n,
            p[1].t1,
            p[1].t2,
            p[1].n,
            p[2].t1,
            p[2].t2,
            p[2].n,
            c_r * self.rot_term,
            c_l * self.lift_term,
        ]
    }
}
