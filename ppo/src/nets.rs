//! The two MLPs (specification §4): observation → 64 → 64 → output, tanh hidden layers, linear head.
//!
//! Parameters live in plain `Vec<f32>`s (the master copy that Adam updates and checkpoints
//! store). The hand-written forward here serves rollouts (batch 1); the update's batched
//! forward (`fused.rs`) sums in the same order and gives the same bits (tested). Candle's
//! forward over [`MlpVars`] is the reference the update is tested against; they agree to ~1e-6
//! (tested); all are deterministic.
//!
//! Both use [`fast_tanh`], a rational approximation that the compiler vectorises, instead of
//! libm's scalar `tanhf`: at batch 64, `tanhf` took about two thirds of a candle minibatch
//! step. It is within 3e-7 of tanh everywhere.

use candle_core::{CpuStorage, CustomOp1, Device, Layout, Shape, Tensor, Var};
use experiment::ppo_config::InitScheme;
use rand_chacha::ChaCha8Rng;

use crate::gaussian::standard_normal;

/// One dense layer, weights stored `[in, out]` row-major so that `y = x·W + b`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    pub n_in: usize,
    pub n_out: usize,
    pub w: Vec<f32>,
    pub b: Vec<f32>,
}

impl Dense {
    /// `gain` is the norm of each output unit's weight vector (normc) or the orthogonal gain.
    fn init(n_in: usize, n_out: usize, scheme: InitScheme, gain: f64, rng: &mut ChaCha8Rng) -> Self {
        let mut w = vec![0f32; n_in * n_out];
        match scheme {
            InitScheme::Normc => {
                // OpenAI Baselines' normc_initializer: Gaussian, each output column rescaled to
                // norm `gain`.
                let g: Vec<f64> = (0..n_in * n_out).map(|_| standard_normal(rng)).collect();
                for j in 0..n_out {
                    let norm = (0..n_in).map(|i| g[i * n_out + j].powi(2)).sum::<f64>().sqrt();
                    for i in 0..n_in {
                        w[i * n_out + j] = (gain * g[i * n_out + j] / norm) as f32;
                    }
                }
            }
            InitScheme::Orthogonal => {
                let q = orthogonal(n_in, n_out, rng);
                for (dst, v) in w.iter_mut().zip(q) {
                    *dst = (gain * v) as f32;
                }
            }
        }
        Dense { n_in, n_out, w, b: vec![0.0; n_out] }
    }

    /// y = x·W + b for one input.
    fn forward_into(&self, x: &[f32], y: &mut [f32]) {
        y.copy_from_slice(&self.b);
        for (i, &xi) in x.iter().enumerate() {
            let row = &self.w[i * self.n_out..(i + 1) * self.n_out];
            for (yj, &wij) in y.iter_mut().zip(row) {
                *yj += xi * wij;
            }
        }
    }
}

/// A random `[rows, cols]` matrix with orthonormal rows or columns (whichever are fewer), by
/// modified Gram–Schmidt on a Gaussian matrix, as `torch.nn.init.orthogonal_` does by QR.
fn orthogonal(rows: usize, cols: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let (n, m) = if rows >= cols { (cols, rows) } else { (rows, cols) };
    // n vectors of length m, orthonormalised.
    let mut v: Vec<Vec<f64>> = (0..n).map(|_| (0..m).map(|_| standard_normal(rng)).collect()).collect();
    for k in 0..n {
        let (done, rest) = v.split_at_mut(k);
        let vk = &mut rest[0];
        for vj in done.iter() {
            let d: f64 = vk.iter().zip(vj).map(|(a, b)| a * b).sum();
            vk.iter_mut().zip(vj).for_each(|(a, b)| *a -= d * b);
        }
        let norm = vk.iter().map(|x| x * x).sum::<f64>().sqrt();
        vk.iter_mut().for_each(|x| *x /= norm);
    }
    let mut out = vec![0.0; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            out[r * cols + c] = if rows >= cols { v[c][r] } else { v[r][c] };
        }
    }
    out
}

/// Two tanh hidden layers and a linear head.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    pub layers: [Dense; 3],
}

impl Mlp {
    /// Hidden layers get gain √2 (orthogonal) or 1 (normc); the head gets `head_gain`.
    pub fn init(n_in: usize, hidden: usize, n_out: usize, scheme: InitScheme, head_gain: f64, rng: &mut ChaCha8Rng) -> Self {
        let hidden_gain = match scheme {
            InitScheme::Orthogonal => std::f64::consts::SQRT_2,
            InitScheme::Normc => 1.0,
        };
        Mlp {
            layers: [
                Dense::init(n_in, hidden, scheme, hidden_gain, rng),
                Dense::init(hidden, hidden, scheme, hidden_gain, rng),
                Dense::init(hidden, n_out, scheme, head_gain, rng),
            ],
        }
    }

    pub fn n_in(&self) -> usize {
        self.layers[0].n_in
    }
    pub fn n_out(&self) -> usize {
        self.layers[2].n_out
    }

    /// The hand-written forward for one input.
    pub fn forward(&self, x: &[f32]) -> Vec<f32> {
        let [l1, l2, l3] = &self.layers;
        let mut h1 = vec![0f32; l1.n_out];
        let mut h2 = vec![0f32; l2.n_out];
        let mut y = vec![0f32; l3.n_out];
        l1.forward_into(x, &mut h1);
        h1.iter_mut().for_each(|v| *v = fast_tanh(*v));
        l2.forward_into(&h1, &mut h2);
        h2.iter_mut().for_each(|v| *v = fast_tanh(*v));
        l3.forward_into(&h2, &mut y);
        y
    }

    /// The six parameter arrays in a fixed order (w1, b1, w2, b2, w3, b3) with their shapes.
    pub fn params(&self) -> Vec<(&[f32], Vec<usize>)> {
        self.layers.iter().flat_map(|l| [(&l.w[..], vec![l.n_in, l.n_out]), (&l.b[..], vec![l.n_out])]).collect()
    }

    pub fn params_mut(&mut self) -> Vec<&mut Vec<f32>> {
        self.layers.iter_mut().flat_map(|l| [&mut l.w, &mut l.b]).collect()
    }
}

/// Candle views of an [`Mlp`]'s parameters, for the differentiable forward.
pub struct MlpVars {
    pub vars: Vec<Var>,
}

impl MlpVars {
    pub fn new(mlp: &Mlp, dev: &Device) -> candle_core::Result<Self> {
        let vars = mlp
            .params()
            .into_iter()
            .map(|(data, shape)| Var::from_tensor(&Tensor::from_slice(data, shape, dev)?))
            .collect::<candle_core::Result<_>>()?;
        Ok(MlpVars { vars })
    }

    /// `x` is `[batch, n_in]`; returns `[batch, n_out]`.
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let v = &self.vars;
        let h = x.matmul(v[0].as_tensor())?.broadcast_add(v[1].as_tensor())?.apply_op1(FastTanh)?;
        let h = h.matmul(v[2].as_tensor())?.broadcast_add(v[3].as_tensor())?.apply_op1(FastTanh)?;
        h.matmul(v[4].as_tensor())?.broadcast_add(v[5].as_tensor())
    }
}

/// tanh(x) as the ratio of an odd degree-13 and an even degree-6 polynomial on x clamped to
/// ±7.9988 (Eigen's `generic_fast_tanh_float` coefficients); absolute error < 3e-7.
/// Plain multiplies and adds, no fused multiply-add: the same bits on every run.
#[inline]
#[allow(clippy::excessive_precision)] // Eigen's coefficients, as published
pub fn fast_tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.998_811_7;
    const A: [f32; 7] = [4.893_524_6e-3, 6.372_619_3e-4, 1.485_722_4e-5, 5.122_297e-8, -8.604_671_5e-11, 2.000_187_9e-13, -2.760_768_5e-16];
    const B: [f32; 4] = [4.893_525_2e-3, 2.268_434_6e-3, 1.185_347_1e-4, 1.198_258_4e-6];
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let mut p = A[6];
    for &c in A[..6].iter().rev() {
        p = p * x2 + c;
    }
    let mut q = B[3];
    for &c in B[..3].iter().rev() {
        q = q * x2 + c;
    }
    x * p / q
}

/// [`fast_tanh`] as a candle op, with d tanh = 1 − tanh².
struct FastTanh;

impl CustomOp1 for FastTanh {
    fn name(&self) -> &'static str {
        "fast-tanh"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let (CpuStorage::F32(v), Some((start, end))) = (storage, layout.contiguous_offsets()) else {
            candle_core::bail!("fast-tanh takes a contiguous f32 tensor")
        };
        Ok((CpuStorage::F32(v[start..end].iter().map(|&x| fast_tanh(x)).collect()), layout.shape().clone()))
    }

    fn bwd(&self, _arg: &Tensor, res: &Tensor, grad_res: &Tensor) -> candle_core::Result<Option<Tensor>> {
        Ok(Some(grad_res.mul(&res.sqr()?.affine(-1.0, 1.0)?)?))
    }
}

/// Running mean and variance of observations (OpenAI Baselines' `RunningMeanStd`), for the
/// optional observation normalisation. Normalised values are clipped to ±5 as in PPO1.
#[derive(Debug, Clone, PartialEq)]
pub struct ObsNorm {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub count: f64,
}

impl ObsNorm {
    pub fn new(dim: usize) -> Self {
        ObsNorm { mean: vec![0.0; dim], var: vec![1.0; dim], count: 1e-4 }
    }

    /// Merges a batch of `rows` observations (row-major) into the running moments.
    pub fn update(&mut self, obs: &[f32], dim: usize) {
        let n = (obs.len() / dim) as f64;
        if n == 0.0 {
            return;
        }
        for d in 0..dim {
            let col = obs.iter().skip(d).step_by(dim).map(|&v| v as f64);
            let bm = col.clone().sum::<f64>() / n;
            let bv = col.map(|v| (v - bm).powi(2)).sum::<f64>() / n;
            let delta = bm - self.mean[d];
            let tot = self.count + n;
            let m2 = self.var[d] * self.count + bv * n + delta * delta * self.count * n / tot;
            self.mean[d] += delta * n / tot;
            self.var[d] = m2 / tot;
        }
        self.count += n;
    }

    pub fn apply(&self, obs: &[f32]) -> Vec<f32> {
        obs.iter().zip(self.mean.iter().zip(&self.var)).map(|(&o, (&m, &v))| ((o as f64 - m) / (v + 1e-8).sqrt()).clamp(-5.0, 5.0) as f32).collect()
    }
}

/// [`fast_tanh`] on a tensor, differentiable.
pub fn tanh_tensor(x: &Tensor) -> candle_core::Result<Tensor> {
    x.apply_op1(FastTanh)
}
