//! Tabular Q-learning (being written).
