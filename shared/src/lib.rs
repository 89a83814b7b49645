//! The fast-Floquet engine shared by the `floquet` coordinator and its workers.
//!
//! Data flows one way: a model (a [`system::PeriodicSystem`]; the shipped ones and their
//! case files live in the `floquet-models` crate) → [`columns`] (perturbed initial conditions integrated in fixed-width chunks) →
//! [`farm`] (who integrates them) → [`shooting`] (Jacobian, damped Newton, Eqs. 23-30 of
//! the paper) → [`stability`] (EFTM eigenanalysis, Eqs. 15 and 32-35). [`analysis::analyze`]
//! runs the whole chain for any [`system::PeriodicSystem`] and any [`farm::Farm`].
//!
//! The numerics do no I/O and never name a transport: the coordinator reads files and
//! prints reports, and a farm implementation decides where columns are integrated. This
//! crate does not depend on iceoryx2: the shared-memory farm and its process boundary
//! live in the `floquet-farm` crate.

pub mod accuracy;
pub mod analysis;
pub mod columns;
pub mod diagnosis;
pub mod dual;
pub mod eigen;
pub mod farm;
pub mod integrate;
pub mod krylov;
pub mod linearize;
pub mod ode;
pub mod permutation;
pub mod progress;
pub mod shape;
pub mod shooting;
pub mod stability;
pub mod sweep;
pub mod system;
pub mod testing;

pub use faer;
