//! Classic control environments with Gymnasium's dynamics (being written).
