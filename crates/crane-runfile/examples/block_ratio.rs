//! How well a run file compresses in blocks of a given size (docs/run-file.md, "Size
//! on disk"): the measurement behind the logger's choice of one zstd stream flushed per
//! batch.
//!
//! `cargo run --release -p crane-runfile --example block_ratio -- FILE [LEVEL]`
//!
//! The frames of FILE (an uncompressed, version-1 run file) are grouped into batches of
//! about 4.5 kB, 45 kB and 450 kB (10, 100 and 1000 ticks of the rig at 1 kHz) and
//! compressed at LEVEL (default 3) three ways: each batch on its own (independent
//! blocks), one stream flushed at the end of each batch (what the logger writes), and
//! the whole file at once; and the CPU time the logger's encoder
//! (`crane_runfile::BlockEncoder`) takes for the batches of 4.5 kB, per second of the
//! run's records at 1 kHz (one tick: 450 bytes).

use std::io;
use zstd::stream::raw::{Encoder, InBuffer, Operation, OutBuffer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: block_ratio FILE [LEVEL]")?;
    let level: i32 = args.next().map_or(Ok(3), |l| l.parse())?;
    let bytes = std::fs::read(&path)?;
    let (header, start) = crane_runfile::read_preamble(&bytes)?;
    // The frame boundaries, from the reader.
    let mut ends = Vec::new();
    let mut frames = crane_runfile::Frames::new(&bytes, start, &header);
    while let Some(Ok(_)) = frames.next() {
        ends.push(frames.position());
    }
    let body = &bytes[start..*ends.last().ok_or("no frames")?];
    println!("{path}: {} bytes of frames, zstd level {level}", body.len());
    let whole = zstd::bulk::compress(body, level)?.len();
    println!("  whole file at once: {:.2}x", ratio(body.len(), whole));
    for target in [4_500, 45_000, 450_000] {
        let batches = batches(&ends, start, target);
        let mut independent = 0;
        let mut compressor = zstd::bulk::Compressor::new(level)?;
        let mut stream = Encoder::new(level)?;
        let mut streamed = 0;
        let mut out = Vec::with_capacity(1 << 20);
        for &(a, b) in &batches {
            out.clear();
            independent += compressor.compress_to_buffer(&bytes[a..b], &mut out)?;
            out.clear();
            streamed += flushed(&mut stream, &bytes[a..b], &mut out)?;
        }
        println!(
            "  batches of {target} bytes ({} batches): independent {:.2}x, one stream flushed per batch {:.2}x",
            batches.len(),
            ratio(body.len(), independent),
            ratio(body.len(), streamed),
        );
    }
    let batches = batches(&ends, start, 4_500);
    let mut encoder = crane_runfile::BlockEncoder::new(level, 1 << 20)?;
    let mut written = 0;
    // CPU time, not wall time: the figure must not depend on what else the machine runs.
    let cpu = || -> Result<f64, nix::Error> {
        let t = nix::time::clock_gettime(nix::time::ClockId::CLOCK_PROCESS_CPUTIME_ID)?;
        Ok(t.tv_sec() as f64 + t.tv_nsec() as f64 * 1e-9)
    };
    let t = cpu()?;
    for _ in 0..5 {
        for &(a, b) in &batches {
            written += encoder.encode(&bytes[a..b])?.len();
        }
    }
    let per_pass = (cpu()? - t) / 5.0;
    let rig_s = body.len() as f64 / 450_000.0;
    println!(
        "  BlockEncoder, 4.5 kB batches: {:.2}x, {:.1} ms of CPU per pass = {:.3} % of one CPU at the rig's 450 kB/s",
        ratio(5 * body.len(), written),
        per_pass * 1e3,
        per_pass / rig_s * 100.0
    );
    Ok(())
}

fn ratio(raw: usize, compressed: usize) -> f64 {
    raw as f64 / compressed as f64
}

/// `(start, end)` of runs of whole frames of about `target` bytes.
fn batches(ends: &[usize], start: usize, target: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut from = start;
    for &end in ends {
        if end - from >= target {
            out.push((from, end));
            from = end;
        }
    }
    if let Some(&last) = ends.last()
        && last > from
    {
        out.push((from, last));
    }
    out
}

/// Feeds `input` to the stream and flushes it; the bytes it produced.
fn flushed(stream: &mut Encoder<'_>, input: &[u8], out: &mut Vec<u8>) -> io::Result<usize> {
    out.reserve(zstd::zstd_safe::compress_bound(input.len()));
    let mut output = OutBuffer::around(out);
    let mut input = InBuffer::around(input);
    while input.pos() < input.src.len() {
        stream.run(&mut input, &mut output)?;
    }
    while stream.flush(&mut output)? > 0 {}
    Ok(output.pos())
}
