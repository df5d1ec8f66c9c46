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
//! the whole file at once.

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
    println!(
        "{path}: {} bytes of frames, zstd level {level}",
        body.len()
    );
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
