//! The bare-metal harness: the kernel's whole pattern pipeline on the Art disparity, on the
//! target, checked against the host kernel bit for bit (docs/kernel.md, "On a controller").
//!
//! The frame and the host's patterns come from `frame_blob.py`, embedded at build time. For each
//! case of the blob (xi = 0.1 and 0.2; the two-pass sampler with each tau solver; the streaming
//! sampler row by row, tau running or given) the harness forms the grid and the pilot image,
//! runs the sampler, and compares S_eta, S2 and tau with the host's. Each kernel call runs
//! between [`sparsescan_count_begin`] and [`sparsescan_count_end`], whose addresses the counting
//! script finds in QEMU's instruction trace; after each it prints `count CASE STAGE` (the order
//! in which the trace's intervals are named) and the call's peak stack, measured by painting
//! the stack below the caller before the call. The exit status is 0 when every case matched,
//! 1 on a mismatch or a refused call, 2 when the blob is malformed or exceeds the buffers.
#![no_std]
#![no_main]

use sparsescan_kernel::bitmap::bitmap_bytes;
use sparsescan_kernel::draw::select_representatives;
use sparsescan_kernel::expand::{expand_representatives, Grid, Neighbourhood};
use sparsescan_kernel::gradient::gradient_magnitude;
use sparsescan_kernel::grid::pilot_axis;
use sparsescan_kernel::pipeline::{refine_knn, Refinement, Workspace};
use sparsescan_kernel::streaming::{stream_scratch_len, StreamOptions, Streamer, TauSource};
use sparsescan_kernel::tau::solve_tau;
use sparsescan_kernel::Draw;

#[cfg(target_arch = "arm")]
#[path = "cortex_m.rs"]
mod platform;
#[cfg(target_arch = "riscv32")]
#[path = "riscv32.rs"]
mod platform;

mod blob;
mod out;

use blob::{Case, Frame, Kind};
use out::Out;

/// The largest image side and pilot grid the caller's buffers hold: Art (463 x 370) at
/// xi = 0.2 has a 117 x 146 grid of M = 17 082 pilot pixels.
const MAX_SIDE: usize = 512;
const MAX_PILOT: usize = 17_408;
/// Square 4-NN: at most four refinement positions per representative.
const NEIGHBOURS: usize = 4;

/// Every buffer the kernel is given: what a controller's firmware provides per frame size
/// (docs/kernel.md lists them), outside .bss so that the static sizes are the program's own.
struct Buffers {
    rows: [u32; MAX_SIDE],
    cols: [u32; MAX_SIDE],
    x1: [f64; MAX_PILOT],
    gradient: [f64; MAX_PILOT],
    keys: [u64; MAX_PILOT],
    selected: [u8; bitmap_bytes(MAX_PILOT)],
    s2: [u32; NEIGHBOURS * MAX_PILOT],
    stream_scratch: [f64; stream_scratch_len(MAX_SIDE)],
}

#[link_section = ".caller_buffers"]
static mut BUFFERS: Buffers = Buffers {
    rows: [0; MAX_SIDE],
    cols: [0; MAX_SIDE],
    x1: [0.0; MAX_PILOT],
    gradient: [0.0; MAX_PILOT],
    keys: [0; MAX_PILOT],
    selected: [0; bitmap_bytes(MAX_PILOT)],
    s2: [0; NEIGHBOURS * MAX_PILOT],
    stream_scratch: [0.0; stream_scratch_len(MAX_SIDE)],
};

/// The trace marks: the counting script takes the executed instructions between a call of the
/// first and the next call of the second. They differ so that no pass could fold them into one.
#[no_mangle]
#[inline(never)]
pub extern "C" fn sparsescan_count_begin() {
    // SAFETY: an empty instruction sequence with no operands.
    unsafe { core::arch::asm!("nop", options(nomem, nostack, preserves_flags)) }
}

/// The end of a counted interval (see [`sparsescan_count_begin`]).
#[no_mangle]
#[inline(never)]
pub extern "C" fn sparsescan_count_end() {
    // SAFETY: an empty instruction sequence with no operands.
    unsafe { core::arch::asm!("nop", "nop", options(nomem, nostack, preserves_flags)) }
}

fn mark_address(mark: extern "C" fn()) -> u64 {
    mark as usize as u64
}

const STACK_PAINT: u32 = 0x5A5A_A5A5;

extern "C" {
    static __stack_bottom: u32;
}

/// Runs `work` between the trace marks and prints `count` and `stack` lines for it.
fn measure<R>(out: &mut Out, case: &[u8], stage: &[u8], work: impl FnOnce() -> R) -> R {
    let bottom = core::ptr::addr_of!(__stack_bottom) as usize;
    let sp = platform::stack_pointer();
    // Paint every word below this frame (a margin of 64 bytes for the call itself).
    let mut word = bottom;
    while word + 64 < sp {
        // SAFETY: [bottom, sp) is this program's stack region below the live frames.
        unsafe { core::ptr::write_volatile(word as *mut u32, STACK_PAINT) };
        word += 4;
    }
    sparsescan_count_begin();
    let result = work();
    sparsescan_count_end();
    let mut lowest = bottom;
    // SAFETY: reads of the painted region only.
    while lowest + 64 < sp && unsafe { core::ptr::read_volatile(lowest as *const u32) } == STACK_PAINT {
        lowest += 4;
    }
    out.text(b"count ").text(case).text(b" ").text(stage).line();
    out.text(b"stack ").text(case).text(b" ").text(stage).text(b" ").int(sp.saturating_sub(lowest) as u64).line();
    result
}

// The kernel's entry points, each its own function, so that .ci/embedded.sh can walk the call
// graph from each of them to the panic handler in the linked program.
#[inline(never)]
fn api_pilot_axis(length: usize, ratio: f64, out: &mut [u32]) -> sparsescan_kernel::Result<usize> {
    pilot_axis(length, ratio, out)
}

/// What a two-pass call writes: the S_eta bitmap and S2.
struct Pattern<'a> {
    selected: &'a mut [u8],
    s2: &'a mut [u32],
}

#[inline(never)]
fn api_refine_knn(x1: &[f64], grid: &Grid<'_>, options: &Refinement, work: Workspace<'_>, out: Pattern<'_>) -> sparsescan_kernel::Result<sparsescan_kernel::pipeline::Refined> {
    refine_knn(x1, grid, options, work, out.selected, out.s2)
}

#[inline(never)]
fn api_gradient(x1: &[f64], nh: usize, nw: usize, gradient: &mut [f64]) -> sparsescan_kernel::Result<()> {
    gradient_magnitude(x1, nh, nw, gradient)
}

// The staged calls take the fused call's options, so that both run the same configuration.
#[inline(never)]
fn api_solve_tau(a: &[f64], options: &Refinement, keys: &mut [u64]) -> sparsescan_kernel::Result<sparsescan_kernel::Tau> {
    solve_tau(a, options.count, options.solver, options.iterations, keys)
}

#[inline(never)]
fn api_select(a: &[f64], options: &Refinement, keys: &mut [u64], selected: &mut [u8]) -> sparsescan_kernel::Result<sparsescan_kernel::Tau> {
    select_representatives(a, options.count, options.draw, options.solver, options.iterations, keys, selected)
}

#[inline(never)]
fn api_expand(selected: &[u8], grid: &Grid<'_>, s2: &mut [u32]) -> sparsescan_kernel::Result<usize> {
    expand_representatives(selected, grid, Neighbourhood::Square, s2)
}

#[inline(never)]
fn api_stream_new<'a, 'g>(
    grid: &'a Grid<'g>,
    options: StreamOptions,
    scratch: &'a mut [f64],
    selected: &'a mut [u8],
) -> sparsescan_kernel::Result<Streamer<'a, 'g>> {
    Streamer::new(grid, options, scratch, selected)
}

/// Where the streaming sampler's refinement positions go: the S2 buffer, refusing to overrun it.
struct Emitted<'a> {
    s2: &'a mut [u32],
    len: usize,
    overran: bool,
}

impl Emitted<'_> {
    fn push(&mut self, index: u32) {
        match self.s2.get_mut(self.len) {
            Some(slot) => {
                *slot = index;
                self.len += 1;
            }
            None => self.overran = true,
        }
    }
}

#[inline(never)]
fn api_push_row(streamer: &mut Streamer<'_, '_>, row: &[f64], emitted: &mut Emitted<'_>) -> sparsescan_kernel::Result<()> {
    streamer.push_row(row, &mut |index| emitted.push(index))
}

#[inline(never)]
fn api_finish(streamer: Streamer<'_, '_>, emitted: &mut Emitted<'_>) -> sparsescan_kernel::Result<sparsescan_kernel::streaming::StreamEnd> {
    streamer.finish(&mut |index| emitted.push(index))
}

/// Why the harness stops with a non-zero status.
enum Failure {
    /// The blob is malformed or larger than the buffers (status 2).
    Blob(&'static [u8]),
    /// The kernel refused a call or gave another pattern than the host (status 1).
    Pattern,
}

/// The pilot image x1 of `frame` on the grid `rows` x `cols`: value / 255, 0 (unknown) as NaN.
fn read_pilot(frame: &Frame<'_>, rows: &[u32], cols: &[u32], x1: &mut [f64]) -> bool {
    let mut values = x1.iter_mut();
    for &r in rows {
        for &c in cols {
            let (Some(value), Some(slot)) = (frame.pixel(r as usize, c as usize), values.next()) else {
                return false;
            };
            *slot = if value == 0 { f64::NAN } else { f64::from(value) / 255.0 };
        }
    }
    true
}

fn report(out: &mut Out, name: &[u8], what: &[u8], ok: bool) -> bool {
    out.text(b"check ").text(name).text(b" ").text(what).text(if ok { b" ok" } else { b" MISMATCH" }).line();
    ok
}

fn same_pattern(out: &mut Out, name: &[u8], case: &Case<'_>, selected: &[u8], s2: &[u32], tau: f64) -> bool {
    let bits = report(out, name, b"S_eta", selected.get(..case.selected.len()) == Some(case.selected));
    let same_s2 = s2.len() == case.s2_len() && s2.iter().zip(case.s2()).all(|(&a, b)| a == b);
    let positions = report(out, name, b"S2", same_s2);
    if !same_s2 {
        if let Some((at, (a, b))) = s2.iter().zip(case.s2()).enumerate().find(|(_, (&a, b))| a != *b) {
            out.text(b"first difference at ").int(at as u64).text(b": ").int(u64::from(*a)).text(b" vs the host's ").int(u64::from(b)).line();
        }
    }
    let same_tau = report(out, name, b"tau", tau.to_bits() == case.tau.to_bits());
    out.text(b"pattern ").text(name).text(b" selected_bytes=").int(case.selected.len() as u64);
    out.text(b" s2=").int(s2.len() as u64).text(b" m=").int((case.nh * case.nw) as u64).line();
    bits && positions && same_tau
}

fn run_case(out: &mut Out, buffers: &mut Buffers, frame: &Frame<'_>, case: &Case<'_>, name: &[u8]) -> Result<(), Failure> {
    let Buffers { rows, cols, x1, gradient, keys, selected, s2, stream_scratch } = buffers;
    let nh = measure(out, name, b"grid-rows", || api_pilot_axis(frame.height, case.pilot_ratio, rows));
    let nw = measure(out, name, b"grid-cols", || api_pilot_axis(frame.width, case.pilot_ratio, cols));
    let (Ok(nh), Ok(nw)) = (nh, nw) else { return Err(Failure::Pattern) };
    if (nh, nw) != (case.nh, case.nw) {
        report(out, name, b"grid", false);
        return Err(Failure::Pattern);
    }
    let (Some(rows), Some(cols)) = (rows.get(..nh), cols.get(..nw)) else { return Err(Failure::Blob(b"grid larger than the buffers")) };
    let m = nh * nw;
    if m > MAX_PILOT || nw > MAX_SIDE || case.count > m {
        return Err(Failure::Blob(b"pilot grid larger than the buffers"));
    }
    let Ok(grid) = Grid::new(rows, cols, frame.height, frame.width) else { return Err(Failure::Pattern) };
    let x1 = &mut x1[..m];
    if !measure(out, name, b"pilot", || read_pilot(frame, rows, cols, x1)) {
        return Err(Failure::Blob(b"grid outside the frame"));
    }
    let selected = &mut selected[..bitmap_bytes(m)];
    let s2 = &mut s2[..NEIGHBOURS * m];
    let draw = Draw::Random { seed: case.seed };
    match case.kind {
        Kind::TwoPass(solver) => {
            let options = Refinement { count: case.count, neighbourhood: Neighbourhood::Square, draw, solver, iterations: case.iterations };
            let work = Workspace { gradient: &mut gradient[..], keys: &mut keys[..] };
            let refined = measure(out, name, b"refine_knn", || api_refine_knn(x1, &grid, &options, work, Pattern { selected, s2 }));
            let Ok(refined) = refined else { return Err(Failure::Pattern) };
            let fused = same_pattern(out, name, case, selected, &s2[..refined.s2_len], refined.tau.tau);

            // The same pipeline stage by stage: gradient, tau, the draw (select_representatives
            // solves tau again, so the draw's count is select minus tau), the expansion.
            let gradient = &mut gradient[..m];
            let staged = measure(out, name, b"gradient", || api_gradient(x1, nh, nw, gradient));
            let tau = measure(out, name, b"tau", || api_solve_tau(gradient, &options, keys));
            let drawn = measure(out, name, b"select", || api_select(gradient, &options, keys, selected));
            let expanded = measure(out, name, b"expand", || api_expand(selected, &grid, s2));
            let (Ok(()), Ok(tau), Ok(drawn), Ok(len)) = (staged, tau, drawn, expanded) else { return Err(Failure::Pattern) };
            let stages = same_pattern(out, name, case, selected, &s2[..len], drawn.tau);
            if fused && stages && report(out, name, b"tau-alone", tau.tau.to_bits() == drawn.tau.to_bits()) {
                Ok(())
            } else {
                Err(Failure::Pattern)
            }
        }
        Kind::Streaming(given) => {
            let tau = given.map_or(TauSource::Running, TauSource::Given);
            let options = StreamOptions { count: case.count, neighbourhood: Neighbourhood::Square, seed: case.seed, tau };
            let scratch = &mut stream_scratch[..stream_scratch_len(nw)];
            let started = measure(out, name, b"stream-new", || api_stream_new(&grid, options, scratch, selected));
            let Ok(mut streamer) = started else { return Err(Failure::Pattern) };
            let mut emitted = Emitted { s2, len: 0, overran: false };
            for row in x1.chunks(nw) {
                if measure(out, name, b"row", || api_push_row(&mut streamer, row, &mut emitted)).is_err() {
                    return Err(Failure::Pattern);
                }
            }
            let end = measure(out, name, b"finish", || api_finish(streamer, &mut emitted));
            let Ok(end) = end else { return Err(Failure::Pattern) };
            let Emitted { s2, len, overran } = emitted;
            if overran || end.emitted != len {
                report(out, name, b"S2-length", false);
                return Err(Failure::Pattern);
            }
            if same_pattern(out, name, case, selected, &s2[..len], end.tau) {
                Ok(())
            } else {
                Err(Failure::Pattern)
            }
        }
    }
}

/// The panic-path check's test of itself (`.ci/embedded.sh` builds it, with
/// `SPARSESCAN_EMBEDDED_PANIC_PROBE` set, into the corrupted-blob harness only): an entry point
/// whose index the optimiser cannot bound, so that it keeps a path to `panic_bounds_check`,
/// which `panic_paths.py` must report.
#[cfg(panic_probe)]
#[inline(never)]
fn api_panic_probe(values: &[u32], at: usize) -> u32 {
    values[at]
}

fn run(out: &mut Out) -> Result<(), Failure> {
    // SAFETY: the only reference to BUFFERS, taken once, on the one thread.
    let buffers = unsafe { &mut *core::ptr::addr_of_mut!(BUFFERS) };
    let (frame, mut cases) = blob::open().map_err(Failure::Blob)?;
    if frame.height > MAX_SIDE || frame.width > MAX_SIDE {
        return Err(Failure::Blob(b"frame larger than the buffers"));
    }
    // The counting script's trace addresses (on Arm, bit 0 is the Thumb bit of the pointer).
    out.text(b"marks ").int(mark_address(sparsescan_count_begin)).text(b" ").int(mark_address(sparsescan_count_end)).line();
    out.text(b"frame ").int(frame.height as u64).text(b" ").int(frame.width as u64).line();
    // An empty interval: what the marks themselves cost, to subtract.
    measure(out, b"marks", b"empty", || ());
    #[cfg(panic_probe)]
    out.text(b"probe ").int(api_panic_probe(&buffers.rows, core::hint::black_box(0)) as u64).line();
    let mut failed = false;
    while let Some(case) = cases.next_case().map_err(Failure::Blob)? {
        let mut name = out::Name::new();
        case.write_name(&mut name);
        out.text(b"case ").text(name.as_bytes()).line();
        match run_case(out, buffers, &frame, &case, name.as_bytes()) {
            Ok(()) => {}
            Err(Failure::Pattern) => failed = true,
            Err(blob) => return Err(blob),
        }
    }
    if failed {
        Err(Failure::Pattern)
    } else {
        Ok(())
    }
}

/// The program: 0 when every pattern matched the host's.
#[no_mangle]
pub extern "C" fn sparsescan_main() -> i32 {
    let mut out = Out::new();
    let status = match run(&mut out) {
        Ok(()) => {
            out.text(b"result pass").line();
            0
        }
        Err(Failure::Pattern) => {
            out.text(b"result fail: a pattern differs from the host kernel's, or a call was refused").line();
            1
        }
        Err(Failure::Blob(why)) => {
            out.text(b"result fail: frame blob: ").text(why).line();
            2
        }
    };
    out.flush();
    status
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    platform::write(b"result fail: panic\n");
    platform::exit(3)
}
