//! Evaluation of registered hypotheses at a look (placeholder: being written).
