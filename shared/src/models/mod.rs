//! Systems that come with the engine: linear periodic systems from other codes, a
//! nonlinear Q-fold symmetric test system with controls and trim, and the rotor model.

pub mod duffing;
pub mod linear;
pub mod rotor;
