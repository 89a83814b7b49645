//! The worker farms behind the engine's `Farm` trait, and their process boundary.
//!
//! The numerics crate (`floquet-shared`) knows only `Farm`; this crate is the only one
//! that names a transport. `messages` holds the wire types and the iceoryx2 service
//! builders both sides open (one function each, so coordinator and workers agree); `shm`
//! is the coordinator's side of the zero-copy shared-memory farm. A second transport (an
//! MPI farm for runs across machines) belongs here as a sibling module behind the same
//! trait.

pub mod messages;
pub mod shm;

pub use shm::{FarmOptions, ShmFarm};

/// Whether process `pid` still runs (Linux: its /proc entry exists).
pub fn pid_alive(pid: u64) -> bool {
    std::path::Path::new(&format!("/proc/{pid}")).exists()
}
