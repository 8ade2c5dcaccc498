//! Sensor data as the core sees it: laser scans and joystick input, with the time they were
//! taken. This module knows nothing about drivers, topics or the simulator.

pub mod joystick;
pub mod scan;
