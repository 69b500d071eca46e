//! (stage `report`: see the design doc; filled in by its issue.)

pub mod chart;
