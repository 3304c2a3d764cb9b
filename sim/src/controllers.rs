//! Scripted controllers for the `waddington sim` command and the tests: they map the step
//! number and observation to 7 actions, like a policy would.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::SimConfig;
use crate::env::ACTION_DIM;

/// A controller that is not a trained policy.
#[derive(Debug, Clone)]
pub enum Controller {
    /// Palm held at the top, fingers open: the hand never touches the ball.
    Idle,
    /// Seeded uniform actions in [−1, 1].
    Random(Box<ChaCha8Rng>),
    /// A scripted grasp: lower, close, raise to hold the ball in the lift band.
    Lift(LiftScript),
}

impl Controller {
    pub fn idle() -> Self {
        Controller::Idle
    }

    pub fn random(seed: u64) -> Self {
        Controller::Random(Box::new(ChaCha8Rng::seed_from_u64(seed)))
    }

    pub fn lift(config: &SimConfig, object: &crate::ObjectSpec) -> Self {
        Controller::Lift(LiftScript::new(config, object))
    }

    /// The actions for control step `step` (0-based) given the current observation.
    pub fn act(&mut self, step: u32, obs: &[f32]) -> [f32; ACTION_DIM] {
        match self {
            Controller::Idle => [1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0],
            Controller::Random(rng) => std::array::from_fn(|_| rng.random_range(-1.0f32..=1.0)),
            Controller::Lift(script) => script.act(step, obs),
        }
    }
}

/// Lower the open hand around the ball, close the fingers, then raise the palm to the height
/// that puts the ball centre at z_d, compensating the servo's sag M·g/k.
#[derive(Debug, Clone)]
pub struct LiftScript {
    /// Slide actions: while grasping (low) and while holding (raised).
    pub low_action: f32,
    pub hold_action: f32,
    /// Finger actions while open and while closed (q1, q2).
    pub open: [f32; 2],
    pub closed: [f32; 2],
    /// Control steps at which the fingers close and the palm starts to rise.
    pub close_at: u32,
    pub raise_at: u32,
    /// Control steps over which the palm target ramps up.
    pub raise_steps: u32,
}

impl LiftScript {
    pub fn new(config: &SimConfig, object: &crate::ObjectSpec) -> Self {
        let g = config.gravity_m_s2;
        let k = config.palm_stiffness_n_per_m;
        let low_slide = config.slide_range_m[0];
        // Lift wanted: the ball centre from its radius up to z_d.
        let lift = config.desired_centre_height_m - object.radius_m;
        let sag_loaded = (config.hand_mass_kg() + object.mass_kg) * g / k;
        // The grasp holds the ball's centre this far below where the palm's travel alone would
        // put it: 6 mm for the 50 g balls, about 19 mm for the 5 g ones, which the closing
        // fingers squeeze higher (measured for this grasp with a grid over hold heights, in the
        // world with and without planar locks: O1 74 %, O2 71–72 % in the band either way).
        let light = (1.0 - object.mass_kg / 0.050).clamp(0.0, 1.0);
        let grasp_drop = 0.006 + 0.014 * light;
        let hold_slide = low_slide + lift + sag_loaded - grasp_drop;
        // Close the base joints further on the larger ball (measured by the same grid).
        let q1_closed = if object.radius_m >= 0.0325 { 0.6 } else { 0.4 };
        LiftScript {
            low_action: -1.0,
            hold_action: config.slide_action(hold_slide) as f32,
            open: [-0.4, -1.0],
            closed: [q1_closed, 0.2],
            close_at: 120,
            raise_at: 170,
            raise_steps: 60,
        }
    }

    pub fn act(&mut self, step: u32, _obs: &[f32]) -> [f32; ACTION_DIM] {
        let fingers = if step < self.close_at { self.open } else { self.closed };
        let palm = if step < self.raise_at {
            self.low_action
        } else {
            let s = ((step - self.raise_at) as f32 / self.raise_steps as f32).min(1.0);
            self.low_action + (self.hold_action - self.low_action) * s
        };
        [palm, fingers[0], fingers[1], fingers[0], fingers[1], fingers[0], fingers[1]]
    }
}
