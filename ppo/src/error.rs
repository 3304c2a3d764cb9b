//! The learner's one error type.

#[derive(Debug, thiserror::Error)]
pub enum PpoError {
    #[error("invalid PPO config: {0}")]
    Config(String),
    #[error("empty rollout")]
    EmptyRollout,
    #[error("tensor: {0}")]
    Candle(#[from] candle_core::Error),
    #[error("bad model file: {0}")]
    Format(String),
    #[error("io: {0}")]
    Io(std::io::Error),
}
