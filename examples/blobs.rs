//! Writes the benchmark volume of the volume path: twelve overlapping Gaussian
//! blobs in the unit cube, sampled at the centres of N^3 cells, minus 0.5, so
//! that the level 0 lies between them (f32, C order, inside positive):
//! `cargo run --release --example blobs -- N OUT.npy`. The blobs come from a
//! fixed seed, so every run writes the same file. `scripts/volume-bench.sh`
//! renders them.

use std::fs::File;
use std::io::BufWriter;

use npyz::WriterBuilder;

/// The blobs: 12, from this seed.
const BLOBS: usize = 12;
const SEED: u64 = 2026;
/// The level the blobs' sum is taken at (subtracted, so that the file's level is 0).
const LEVEL: f64 = 0.5;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: blobs N OUT.npy (N samples per axis, 2 to 2048)";
    let n: usize = args.next().ok_or(usage)?.parse().map_err(|_| usage)?;
    let out = args.next().ok_or(usage)?;
    if !(2..=2048).contains(&n) {
        return Err(usage.into());
    }
    // Per blob and axis, exp(-(x - c)^2 / (2 s^2)) at every sample: the blob is their product.
    let factors: Vec<[Vec<f32>; 3]> = blobs()
        .iter()
        .map(|&(centre, sigma)| {
            centre.map(|c| {
                (0..n)
                    .map(|i| {
                        let x = (i as f64 + 0.5) / n as f64;
                        (-(x - c).powi(2) / (2.0 * sigma * sigma)).exp() as f32
                    })
                    .collect()
            })
        })
        .collect();
    let shape = [n as u64; 3];
    let file = BufWriter::with_capacity(1 << 20, File::create(&out)?);
    let mut writer = npyz::WriteOptions::<f32>::new()
        .default_dtype()
        .shape(&shape)
        .writer(file)
        .begin_nd()?;
    let mut row = vec![0.0f32; n];
    for i in 0..n {
        for j in 0..n {
            row.fill(-LEVEL as f32);
            for [fx, fy, fz] in &factors {
                let a = fx[i] * fy[j];
                if a > 1e-9 {
                    row.iter_mut().zip(fz).for_each(|(v, &z)| *v += a * z);
                }
            }
            writer.extend(row.iter().copied())?;
        }
    }
    writer.finish()?;
    eprintln!("wrote {out}: {n}^3 samples, {BLOBS} Gaussian blobs (seed {SEED}) minus {LEVEL}");
    Ok(())
}

/// The blobs' centres (in [0.2, 0.8]^3) and widths (0.07 to 0.13), from a
/// linear congruential generator started at [`SEED`].
fn blobs() -> Vec<([f64; 3], f64)> {
    let mut state = SEED;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..BLOBS)
        .map(|_| {
            let centre = [0.2 + 0.6 * next(), 0.2 + 0.6 * next(), 0.2 + 0.6 * next()];
            (centre, 0.07 + 0.06 * next())
        })
        .collect()
}
