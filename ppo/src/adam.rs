//! Adam over plain parameter arrays (so its moments can be checkpointed exactly).
//!
//! Same update as OpenAI Baselines' MpiAdam (PPO1):
//!   m ← β1·m + (1−β1)·g,  v ← β2·v + (1−β2)·g²,
//!   θ ← θ − α·√(1−β2^t)/(1−β1^t) · m / (√v + ε)

#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    /// Steps taken so far.
    pub t: u64,
    /// First and second moments, one array per parameter array.
    pub m: Vec<Vec<f32>>,
    pub v: Vec<Vec<f32>>,
}

impl Adam {
    pub fn new(sizes: &[usize], eps: f64) -> Self {
        Adam {
            beta1: 0.9,
            beta2: 0.999,
            eps,
            t: 0,
            m: sizes.iter().map(|&n| vec![0.0; n]).collect(),
            v: sizes.iter().map(|&n| vec![0.0; n]).collect(),
        }
    }

    /// One step of size `lr` on `params` with gradients `grads` (same layout).
    pub fn step(&mut self, params: &mut [&mut Vec<f32>], grads: &[Vec<f32>], lr: f64) {
        self.t += 1;
        let t = self.t as i32;
        let step = (lr * (1.0 - self.beta2.powi(t)).sqrt() / (1.0 - self.beta1.powi(t))) as f32;
        let (b1, b2, eps) = (self.beta1 as f32, self.beta2 as f32, self.eps as f32);
        for (k, p) in params.iter_mut().enumerate() {
            // Zipped rather than indexed, so that the loop vectorises (the same bits).
            for (((p, m), v), &g) in p.iter_mut().zip(&mut self.m[k]).zip(&mut self.v[k]).zip(&grads[k]) {
                *m = b1 * *m + (1.0 - b1) * g;
                *v = b2 * *v + (1.0 - b2) * g * g;
                *p -= step * *m / (v.sqrt() + eps);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_each_parameter_by_about_lr_against_its_gradient_sign() {
        let mut adam = Adam::new(&[2], 1e-8);
        let mut p = vec![1.0f32, 1.0];
        adam.step(&mut [&mut p], &[vec![3.0, -0.5]], 0.1);
        assert!((p[0] - 0.9).abs() < 1e-5 && (p[1] - 1.1).abs() < 1e-5, "{p:?}");
    }
}
