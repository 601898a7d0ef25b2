//! Sapientino: a grid of coloured cells where a robot must beep colours (being written).
