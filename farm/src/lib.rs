//! The worker farms behind the engine's `Farm` trait, and their process boundary.
//!
//! The numerics crate (`floquet-shared`) knows only `Farm`; this crate and the worker
//! are the only ones that name a transport. `messages` holds the wire types and
//! encodings and the iceoryx2 service builders both sides open (one function each, so
//! coordinator and workers agree); `shm` is the coordinator's side of the zero-copy
//! shared-memory farm; `mpi` (cargo feature `mpi`) the farm across machines, rank 0
//! coordinating the job's other ranks, behind the same trait; `ledger` the bookkeeping of
//! a batch both share (chunks waiting, held, in; the end of a batch). The worker side of
//! both is the `floquet-worker` crate.

mod ledger;
pub mod messages;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod shm;

pub use shm::{FarmOptions, ShmFarm};

/// The farm `opts` asks for, behind the `Farm` trait: the MPI farm for `--farm mpi` (its
/// workers are the job's other ranks), the shared-memory farm otherwise.
pub fn for_system<'s, S: floquet_shared::system::PeriodicSystem>(
    opts: &FarmOptions,
    case_text: &str,
    sys: &'s S,
    integration: &floquet_shared::integrate::IntegrationConfig,
) -> Result<Box<dyn floquet_shared::farm::Farm + 's>, floquet_shared::farm::FarmError> {
    if opts.attach.as_deref() == Some(MPI_FARM_NAME) {
        #[cfg(feature = "mpi")]
        return Ok(Box::new(mpi::MpiFarm::for_system(
            case_text,
            sys,
            opts.worker_timeout,
        )?));
        #[cfg(not(feature = "mpi"))]
        return Err(floquet_shared::farm::FarmError::Startup(no_mpi()));
    }
    Ok(Box::new(ShmFarm::for_system(
        opts,
        case_text,
        sys,
        integration,
    )?))
}

/// The `--farm` name of the MPI farm (reserved: no shared-memory farm takes it).
pub const MPI_FARM_NAME: &str = "mpi";

/// What a build without the `mpi` feature says to `--farm mpi`.
pub fn no_mpi() -> String {
    "--farm mpi: this floquet was built without MPI; build it with `cargo build --release \
     --features mpi` (needs an MPI library, e.g. apt-get install libopenmpi-dev openmpi-bin \
     libclang-dev) and run it under mpirun"
        .into()
}

/// The worker count of `--farm mpi`: the job's ranks but rank 0.
pub fn mpi_workers() -> Result<usize, String> {
    #[cfg(feature = "mpi")]
    return mpi::rank_and_size().map(|(_, size)| (size.max(1) - 1) as usize);
    #[cfg(not(feature = "mpi"))]
    Err(no_mpi())
}

/// Ends MPI if this process started it (a no-op otherwise).
pub fn finalize() {
    #[cfg(feature = "mpi")]
    mpi::finalize();
}

/// Whether process `pid` still runs (Linux: its /proc entry exists).
pub fn pid_alive(pid: u64) -> bool {
    std::path::Path::new(&format!("/proc/{pid}")).exists()
}
