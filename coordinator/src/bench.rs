//! `floquet bench-ipc`: what one Newton iteration's batch costs in the farm's transport.
//! A batch of M + 1 columns of M values goes to the workers and comes back unchanged
//! (`TaskKind::Echo`: no integration), against a plain in-process copy of the same bytes.

use floquet_farm::{FarmOptions, ShmFarm};
use floquet_shared::columns::ColumnBatch;
use serde::Serialize;
use std::time::{Duration, Instant};

#[derive(Serialize)]
pub struct IpcPoint {
    /// M, rows per column (the batch is M × (M + 1)).
    pub order: usize,
    pub bytes: usize,
    pub farm_median_ms: f64,
    pub farm_min_ms: f64,
    pub farm_max_ms: f64,
    pub copy_median_ms: f64,
    /// farm round trip / one in-process copy.
    pub ratio: f64,
}

#[derive(Serialize)]
pub struct IpcReport {
    pub workers: usize,
    pub repeats: usize,
    pub cores: usize,
    pub points: Vec<IpcPoint>,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

pub fn bench_ipc(orders: &[usize], workers: usize, repeats: usize) -> Result<IpcReport, String> {
    let mut points = Vec::new();
    for &want in orders {
        // A Duffing ring of B blades has M = 2B + 3 rows and N + K = M result rows.
        let blades = want.saturating_sub(3).div_ceil(2).max(1);
        let m = 2 * blades + 3;
        let text = format!(
            "kind = \"duffing\"\nname = \"bench-ipc\"\n[duffing]\nblades = {blades}\n[integration]\nsteps_per_rev = {blades}\n"
        );
        let opts = FarmOptions {
            workers,
            attach: None,
            worker_timeout: Duration::from_secs(60),
            startup_timeout: Duration::from_secs(30),
            worker_exe: None,
        };
        let mut farm = ShmFarm::start(&opts, &text, m, m, 2).map_err(|e| e.to_string())?;
        let data: Vec<f64> = (0..m * (m + 1)).map(|i| (i as f64 * 0.618).sin()).collect();
        let batch = ColumnBatch::new(m, m + 1, data);
        // Warm-up: first touch of the shared-memory pages.
        for _ in 0..3 {
            let r = farm.echo(&batch).map_err(|e| e.to_string())?;
            if r.data != batch.data {
                return Err("the echoed batch differs from the one sent".into());
            }
        }
        let mut t_farm = Vec::with_capacity(repeats);
        for _ in 0..repeats {
            let t = Instant::now();
            let r = farm.echo(&batch).map_err(|e| e.to_string())?;
            t_farm.push(t.elapsed().as_secs_f64() * 1e3);
            std::hint::black_box(&r);
        }
        drop(farm);
        let mut dst = vec![0.0; batch.data.len()];
        dst.copy_from_slice(&batch.data); // warm
        let mut t_copy = Vec::with_capacity(repeats);
        for _ in 0..repeats {
            let t = Instant::now();
            dst.copy_from_slice(std::hint::black_box(&batch.data));
            std::hint::black_box(&dst);
            t_copy.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let (fmin, fmax) = (
            t_farm.iter().cloned().fold(f64::INFINITY, f64::min),
            t_farm.iter().cloned().fold(0.0, f64::max),
        );
        let fmed = median(&mut t_farm);
        let cmed = median(&mut t_copy);
        points.push(IpcPoint {
            order: m,
            bytes: 8 * m * (m + 1),
            farm_median_ms: fmed,
            farm_min_ms: fmin,
            farm_max_ms: fmax,
            copy_median_ms: cmed,
            ratio: fmed / cmed,
        });
    }
    Ok(IpcReport {
        workers,
        repeats,
        cores: crate::report::cores(),
        points,
    })
}

pub fn render(r: &IpcReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "farm round trip of one batch (M + 1 columns of M values, echoed by {} workers; {} repeats; {} cores)",
        r.workers, r.repeats, r.cores
    );
    let _ = writeln!(
        s,
        "{:>6} {:>10} {:>12} {:>20} {:>12} {:>8}",
        "M", "MB", "farm ms", "[min, max]", "copy ms", "ratio"
    );
    for p in &r.points {
        let _ = writeln!(
            s,
            "{:>6} {:>10.3} {:>12.3} {:>20} {:>12.4} {:>8.1}",
            p.order,
            p.bytes as f64 / 1e6,
            p.farm_median_ms,
            format!("[{:.3}, {:.3}]", p.farm_min_ms, p.farm_max_ms),
            p.copy_median_ms,
            p.ratio
        );
    }
    s
}
