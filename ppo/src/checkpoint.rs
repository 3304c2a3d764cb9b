//! The file formats, as safetensors bytes: a policy file ([`POLICY_FORMAT`], read and written by
//! `policy.rs`) and the learner's full state ([`STATE_FORMAT`], by `agent.rs`): parameters and
//! Adam moments (f32 tensors), observation statistics (f64), counters and the RNG's seed and
//! position (u64, u8). The header's `__metadata__` holds only the format name: safetensors writes metadata from a hash
//! map in arbitrary order, and the same state must give the same bytes.

use std::collections::HashMap;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use crate::error::PpoError;
use crate::nets::{Dense, Mlp, ObsNorm};

pub(crate) const STATE_FORMAT: &str = "waddington-ppo-state/1";
pub(crate) const POLICY_FORMAT: &str = "waddington-policy/1";

/// Named tensors being written.
#[derive(Default)]
pub(crate) struct Writer {
    tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)>,
    pub meta: HashMap<String, String>,
}

impl Writer {
    pub fn f32(&mut self, name: &str, shape: Vec<usize>, data: &[f32]) {
        let bytes = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.tensors.push((name.to_string(), Dtype::F32, shape, bytes));
    }
    pub fn f64(&mut self, name: &str, data: &[f64]) {
        let bytes = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.tensors.push((name.to_string(), Dtype::F64, vec![data.len()], bytes));
    }
    pub fn u64(&mut self, name: &str, data: &[u64]) {
        let bytes = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.tensors.push((name.to_string(), Dtype::U64, vec![data.len()], bytes));
    }
    pub fn u8(&mut self, name: &str, data: &[u8]) {
        self.tensors.push((name.to_string(), Dtype::U8, vec![data.len()], data.to_vec()));
    }
    pub fn mlp(&mut self, prefix: &str, mlp: &Mlp) {
        for (k, l) in mlp.layers.iter().enumerate() {
            self.f32(&format!("{prefix}.w{}", k + 1), vec![l.n_in, l.n_out], &l.w);
            self.f32(&format!("{prefix}.b{}", k + 1), vec![l.n_out], &l.b);
        }
    }
    pub fn obs_norm(&mut self, norm: &Option<ObsNorm>) {
        if let Some(n) = norm {
            self.f64("obs_norm.mean", &n.mean);
            self.f64("obs_norm.var", &n.var);
            self.f64("obs_norm.count", &[n.count]);
        }
    }
    pub fn finish(self) -> Vec<u8> {
        let views: Vec<(String, TensorView<'_>)> = self
            .tensors
            .iter()
            .map(|(n, dt, shape, bytes)| (n.clone(), TensorView::new(*dt, shape.clone(), bytes).expect("shape matches data")))
            .collect();
        safetensors::tensor::serialize(views, Some(self.meta)).expect("in-memory serialisation")
    }
}

/// Named tensors being read.
pub(crate) struct Reader<'a> {
    st: SafeTensors<'a>,
    /// The file's metadata (its `format` and any other entries).
    pub meta: HashMap<String, String>,
}

impl<'a> Reader<'a> {
    pub fn new(bytes: &'a [u8], format: &str) -> Result<Self, PpoError> {
        let bad = |e: safetensors::SafeTensorError| PpoError::Format(e.to_string());
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(bad)?;
        let meta = header.metadata().clone().unwrap_or_default();
        if meta.get("format").map(String::as_str) != Some(format) {
            return Err(PpoError::Format(format!("not a {format} file (format {:?})", meta.get("format"))));
        }
        Ok(Reader { st: SafeTensors::deserialize(bytes).map_err(bad)?, meta })
    }
    fn raw(&self, name: &str, dtype: Dtype) -> Result<(Vec<usize>, &'a [u8]), PpoError> {
        let t = self.st.tensor(name).map_err(|e| PpoError::Format(format!("{name}: {e}")))?;
        if t.dtype() != dtype {
            return Err(PpoError::Format(format!("{name}: expected {dtype:?}, got {:?}", t.dtype())));
        }
        Ok((t.shape().to_vec(), t.data()))
    }
    pub fn f32(&self, name: &str) -> Result<(Vec<usize>, Vec<f32>), PpoError> {
        let (shape, data) = self.raw(name, Dtype::F32)?;
        Ok((shape, data.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect()))
    }
    pub fn f64(&self, name: &str) -> Result<Vec<f64>, PpoError> {
        let (_, data) = self.raw(name, Dtype::F64)?;
        Ok(data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect())
    }
    pub fn u64(&self, name: &str) -> Result<Vec<u64>, PpoError> {
        let (_, data) = self.raw(name, Dtype::U64)?;
        Ok(data.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().unwrap())).collect())
    }
    pub fn u8(&self, name: &str) -> Result<Vec<u8>, PpoError> {
        Ok(self.raw(name, Dtype::U8)?.1.to_vec())
    }
    /// The one value of a single-element u64 tensor.
    pub fn scalar_u64(&self, name: &str) -> Result<u64, PpoError> {
        match self.u64(name)?[..] {
            [v] => Ok(v),
            _ => Err(PpoError::Format(format!("{name}: expected one value"))),
        }
    }
    pub fn mlp(&self, prefix: &str) -> Result<Mlp, PpoError> {
        let layer = |k: usize| -> Result<Dense, PpoError> {
            let (shape, w) = self.f32(&format!("{prefix}.w{k}"))?;
            let (_, b) = self.f32(&format!("{prefix}.b{k}"))?;
            if shape.len() != 2 || b.len() != shape[1] {
                return Err(PpoError::Format(format!("{prefix}.w{k}: bad shape {shape:?}")));
            }
            Ok(Dense { n_in: shape[0], n_out: shape[1], w, b })
        };
        let layers = [layer(1)?, layer(2)?, layer(3)?];
        if layers[0].n_out != layers[1].n_in || layers[1].n_out != layers[2].n_in {
            return Err(PpoError::Format(format!("{prefix}: layer shapes do not chain")));
        }
        Ok(Mlp { layers })
    }
    pub fn obs_norm(&self) -> Result<Option<ObsNorm>, PpoError> {
        if self.st.tensor("obs_norm.count").is_err() {
            return Ok(None);
        }
        let count = self.f64("obs_norm.count")?.first().copied().ok_or_else(|| PpoError::Format("obs_norm.count empty".into()))?;
        Ok(Some(ObsNorm { mean: self.f64("obs_norm.mean")?, var: self.f64("obs_norm.var")?, count }))
    }
}
