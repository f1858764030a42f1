//! Time of each refinement stage in Rust on a given pilot (the caller of
//! benchmarks/bench_kernel_stages.py, which writes the Art pilot).
//!
//! `cargo run --release --features std --example bench_stages -- X1 ROWS COLS HEIGHT WIDTH COUNT
//! [--repeat N] [--once]` with X1 the pilot values (little-endian f64, raster order) and ROWS, COLS
//! its positions (little-endian u32). Prints the median of N calls (default 501) of each stage:
//! the gradient, tau (with the gradient's check), the draw (`select_representatives` less tau),
//! the expansion (with its count of S_eta) and the whole `refine_knn`, exact solver, random draw,
//! square neighbourhood, seed 7. `--once` runs `refine_knn` once (for callgrind).

use std::hint::black_box;
use std::time::Instant;

use sparsescan_kernel::bitmap::bitmap_bytes;
use sparsescan_kernel::draw::select_representatives;
use sparsescan_kernel::expand::{expand_representatives, Grid, Neighbourhood};
use sparsescan_kernel::gradient::gradient_magnitude;
use sparsescan_kernel::pipeline::{refine_knn, Refinement, Workspace};
use sparsescan_kernel::tau::solve_tau;
use sparsescan_kernel::{Draw, Solver};

fn words<const N: usize>(path: &str) -> Vec<[u8; N]> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    bytes.chunks_exact(N).map(|c| c.try_into().unwrap()).collect()
}

fn median(mut times: Vec<f64>) -> f64 {
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    times[times.len() / 2] / 1e3
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    assert!(args.len() >= 6, "usage: X1 ROWS COLS HEIGHT WIDTH COUNT [--repeat N] [--once]");
    let x1: Vec<f64> = words::<8>(&args[0]).into_iter().map(f64::from_le_bytes).collect();
    let rows: Vec<u32> = words::<4>(&args[1]).into_iter().map(u32::from_le_bytes).collect();
    let cols: Vec<u32> = words::<4>(&args[2]).into_iter().map(u32::from_le_bytes).collect();
    let (height, width, count): (usize, usize, usize) = (args[3].parse().unwrap(), args[4].parse().unwrap(), args[5].parse().unwrap());
    let repeat = args.iter().position(|a| a == "--repeat").map_or(501, |i| args[i + 1].parse().unwrap());
    let grid = Grid::new(&rows, &cols, height, width).unwrap();
    let m = x1.len();
    let (mut gradient, mut keys) = (vec![0.0; m], vec![0u64; m]);
    let (mut selected, mut s2) = (vec![0u8; bitmap_bytes(m)], vec![0u32; 4 * m]);
    let draw = Draw::Random { seed: 7 };
    let options = Refinement { count, neighbourhood: Neighbourhood::Square, draw, solver: Solver::Exact, iterations: 64 };
    if args.iter().any(|a| a == "--once") {
        let out = refine_knn(black_box(&x1), &grid, &options, Workspace { gradient: &mut gradient, keys: &mut keys }, &mut selected, &mut s2);
        println!("{out:?}");
        return;
    }
    let mut times: [Vec<f64>; 5] = Default::default();
    let mut time = |stage: usize, f: &mut dyn FnMut()| {
        let start = Instant::now();
        f();
        times[stage].push(start.elapsed().as_nanos() as f64);
    };
    for _ in 0..repeat {
        time(0, &mut || gradient_magnitude(black_box(&x1), rows.len(), cols.len(), &mut gradient).unwrap());
        time(1, &mut || {
            black_box(solve_tau(black_box(&gradient), count, Solver::Exact, 64, &mut keys).unwrap());
        });
        time(2, &mut || {
            black_box(select_representatives(black_box(&gradient), count, draw, Solver::Exact, 64, &mut keys, &mut selected).unwrap());
        });
        time(3, &mut || {
            black_box(expand_representatives(black_box(&selected), &grid, Neighbourhood::Square, &mut s2).unwrap());
        });
        time(4, &mut || {
            let work = Workspace { gradient: &mut gradient, keys: &mut keys };
            black_box(refine_knn(black_box(&x1), &grid, &options, work, &mut selected, &mut s2).unwrap());
        });
    }
    let [g, t, d, e, all] = times.map(median);
    println!(
        "medians of {repeat}: gradient {g:.1} us, tau {t:.1} us, draw {:.1} us (select {d:.1} less tau), expansion {e:.1} us, refine_knn {all:.1} us",
        d - t
    );
}
