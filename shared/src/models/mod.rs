//! Systems that come with the engine: linear periodic systems from other codes, and a
//! nonlinear Q-fold symmetric test system with controls and trim.

pub mod duffing;
pub mod linear;
