//! `floquet analyze --export DIR`: an analysis's matrices in NumPy's `.npy` format (the
//! `npyz` crate writes it; numpy, Matlab's and Julia's readers take it), each file written
//! atomically (`output::write`).
//!
//! | file | shape | what |
//! |---|---|---|
//! | `monodromy.npy` | n × n, f64 | Φ11 = ∂x(T)/∂x(0) over the shooting interval T (ΔT fast, T_c classical) |
//! | `eftm.npy` | n × n, f64 | Pᵀ Φ11 (fast theory only) |
//! | `eigenvalues.npy` | n, c128 | z̄ of the EFTM (z of the FTM), in the JSON's mode order |
//! | `multipliers.npy` | n, c128 | z = z̄^K over the common period |
//! | `right_vectors.npy` | n × n, c128 | column k: mode k's right vector (unit 2-norm) |
//! | `left_vectors.npy` | n × n, c128 | column k: its left vector y, Fᵀy = z̄y, yᵀx = 1 |
//! | `state_names.json` | | the states' names, in row order |
//! | `azimuths.npy`, `a_matrices.npy` | N; N × n × n | A(ψ_k) on the orbit (`--export-linearization N`) |
//! | `linearization.json` | | whether A is exact (variational) or by differences |

use crate::exit::Failure;
use faer::{c64, Mat};
use floquet_shared::analysis::Analysis;
use floquet_shared::shooting::Theory;
use floquet_shared::system::PeriodicSystem;
use std::path::Path;

/// What `--export` writes (and the Python result carries as arrays).
pub struct Matrices {
    pub state_names: Vec<String>,
    pub monodromy: Mat<f64>,
    pub eftm: Option<Mat<f64>>,
    pub eigenvalues: Vec<c64>,
    pub multipliers: Vec<c64>,
    /// Column k is mode k's vector.
    pub right: Mat<c64>,
    pub left: Mat<c64>,
    /// A(ψ) on the orbit (`--export-linearization N`).
    pub linearization: Option<floquet_shared::linearize::Linearization>,
}

impl Matrices {
    /// The matrices of a converged analysis; with `linearization` = Some(N), also A(ψ) at
    /// N azimuths over the common period on the trim's orbit.
    pub fn of<S: PeriodicSystem>(
        sys: &S,
        an: &Analysis,
        linearization: Option<usize>,
    ) -> Result<Matrices, Failure> {
        let trim = &an.trim;
        let monodromy = trim.phi11();
        // The Krylov paths form no Φ (monodromy and eftm are then 0 × 0) and compute some
        // modes only (the vectors are n × k).
        let eftm = (trim.theory == Theory::Fast && monodromy.nrows() > 0)
            .then(|| floquet_shared::stability::eftm(monodromy.as_ref(), sys.symmetry()));
        let n = sys.states();
        let right = Mat::from_fn(n, an.modes.len(), |i, k| an.modes[k].vector[i]);
        let left = Mat::from_fn(n, an.modes.len(), |i, k| an.modes[k].left_vector[i]);
        let linearization = match linearization {
            None => None,
            Some(count) => {
                let sym = sys.symmetry();
                let period = 2.0 * std::f64::consts::PI * sym.period_revs().value();
                // The trim's own step density (its final grid over its interval).
                let per_period = (trim.grid_steps as f64 * period / trim.interval).ceil() as usize;
                let lin = floquet_shared::linearize::periodic_linearization(
                    sys,
                    trim.initial_state(),
                    trim.controls(),
                    period,
                    count,
                    trim.integration.method,
                    per_period.max(count),
                )
                .map_err(|e| Failure {
                    code: crate::exit::NUMERICAL,
                    message: format!("--export-linearization: the orbit went non-finite: {e}"),
                })?;
                Some(lin)
            }
        };
        Ok(Matrices {
            state_names: sys.state_names(),
            monodromy,
            eftm,
            eigenvalues: an.modes.iter().map(|m| m.eigenvalue).collect(),
            multipliers: an.modes.iter().map(|m| m.multiplier).collect(),
            right,
            left,
            linearization,
        })
    }
}

/// The number of azimuths of A(ψ) (`--export-linearization`, Python's `linearization`).
pub fn check_azimuths(flag: &str, n: Option<usize>) -> Result<(), Failure> {
    match n {
        Some(k) if k == 0 || k > 100_000 => Err(Failure::input(format!(
            "{flag} {k}: expected a number of azimuths from 1 to 100000"
        ))),
        _ => Ok(()),
    }
}

/// `--export DIR` before the run: DIR is created if missing (its parent must exist) and
/// must take a file.
pub fn check_dir(dir: &Path) -> Result<(), Failure> {
    let shown = dir.display();
    if dir.exists() && !dir.is_dir() {
        return Err(Failure::input(format!(
            "--export {shown}: is not a directory; expected a directory (created if missing)"
        )));
    }
    if !dir.exists() {
        std::fs::create_dir(dir).map_err(|e| {
            Failure::input(format!(
                "--export {shown}: cannot create the directory: {e}"
            ))
        })?;
    }
    crate::output::check("--export", &dir.join("monodromy.npy"), &[]).map_err(Failure::input)
}

fn npy_bytes<T: npyz::AutoSerialize>(shape: &[u64], data: impl Iterator<Item = T>) -> Vec<u8> {
    use npyz::WriterBuilder;
    let mut buf = Vec::new();
    {
        let mut w = npyz::WriteOptions::new()
            .default_dtype()
            .shape(shape)
            .writer(&mut buf)
            .begin_nd()
            .expect("writing to memory");
        w.extend(data).expect("writing to memory");
        w.finish().expect("writing to memory");
    }
    buf
}

/// Row-major (C order, numpy's default) bytes of a real matrix.
fn real_matrix(m: &Mat<f64>) -> Vec<u8> {
    let (r, c) = (m.nrows(), m.ncols());
    npy_bytes(&[r as u64, c as u64], (0..r * c).map(|k| m[(k / c, k % c)]))
}

fn complex(z: c64) -> num_complex::Complex<f64> {
    num_complex::Complex::new(z.re, z.im)
}

fn complex_matrix(m: &Mat<c64>) -> Vec<u8> {
    let (r, c) = (m.nrows(), m.ncols());
    npy_bytes(
        &[r as u64, c as u64],
        (0..r * c).map(|k| complex(m[(k / c, k % c)])),
    )
}

fn complex_vector(v: &[c64]) -> Vec<u8> {
    npy_bytes(&[v.len() as u64], v.iter().map(|&z| complex(z)))
}

/// Writes every file of `m` into `dir`; returns their names.
pub fn write(dir: &Path, m: &Matrices) -> Result<Vec<String>, Failure> {
    let mut files: Vec<(&str, Vec<u8>)> = vec![
        ("monodromy.npy", real_matrix(&m.monodromy)),
        ("eigenvalues.npy", complex_vector(&m.eigenvalues)),
        ("multipliers.npy", complex_vector(&m.multipliers)),
        ("right_vectors.npy", complex_matrix(&m.right)),
        ("left_vectors.npy", complex_matrix(&m.left)),
        (
            "state_names.json",
            (serde_json::to_string_pretty(&m.state_names).expect("serializes") + "\n").into_bytes(),
        ),
    ];
    if let Some(f) = &m.eftm {
        files.insert(1, ("eftm.npy", real_matrix(f)));
    }
    if let Some(lin) = &m.linearization {
        let (psi, a) = (&lin.azimuths, &lin.matrices);
        let n = m.monodromy.nrows();
        files.push((
            "azimuths.npy",
            npy_bytes(&[psi.len() as u64], psi.iter().copied()),
        ));
        let source = if lin.exact {
            "the variational right-hand side (exact to round-off)"
        } else {
            "forward differences of the right-hand side (step 1e-7 relative)"
        };
        let about = serde_json::json!({
            "azimuths": psi.len(),
            "period": lin.period,
            "exact": lin.exact,
            "source": source,
        });
        files.push((
            "linearization.json",
            (serde_json::to_string_pretty(&about).expect("serializes") + "\n").into_bytes(),
        ));
        files.push((
            "a_matrices.npy",
            npy_bytes(
                &[a.len() as u64, n as u64, n as u64],
                a.iter()
                    .flat_map(|m| (0..n * n).map(move |k| m[(k / n, k % n)])),
            ),
        ));
    }
    for (name, bytes) in &files {
        crate::output::write(&dir.join(name), bytes).map_err(Failure::io)?;
    }
    Ok(files.into_iter().map(|(n, _)| n.to_string()).collect())
}
