//! Differential-drive navigation: TurtleBot3 Burger with a laser (being written).
