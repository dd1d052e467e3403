//! Block-wise evaluation of a batch: sequential for small batches, across all cores (rayon) for
//! large ones, the first failing row reported.

use rayon::prelude::*;

/// Batches with at least this many rows run in parallel.
pub const PARALLEL_ROWS: usize = 4096;

/// Calls `f(first, outs_b)` for every block of `block_rows` rows (the last may be shorter),
/// `first` the block's first row and `outs_b` its part of each output (`outs[k]` holds
/// `widths[k]` values a row, row-major; `outs_b[0]` has `widths[0] > 0` values per row, which
/// gives the block's length). Returns the lowest-numbered failing row and its message.
pub fn for_each_block<F>(
    rows: usize,
    block_rows: usize,
    outs: &mut [Vec<f64>],
    widths: &[usize],
    f: F,
) -> Result<(), (usize, String)>
where
    F: Fn(usize, &mut [&mut [f64]]) -> Result<(), (usize, String)> + Sync,
{
    debug_assert!(widths[0] > 0 && block_rows > 0);
    debug_assert!(outs.iter().zip(widths).all(|(o, w)| o.len() == rows * w));
    // Block b's part of every output.
    let blocks = rows.div_ceil(block_rows);
    let mut parts: Vec<Vec<&mut [f64]>> = (0..blocks)
        .map(|_| Vec::with_capacity(outs.len()))
        .collect();
    for (out, &w) in outs.iter_mut().zip(widths) {
        if w == 0 {
            parts.iter_mut().for_each(|p| p.push(&mut []));
        } else {
            for (p, chunk) in parts.iter_mut().zip(out.chunks_mut(block_rows * w)) {
                p.push(chunk);
            }
        }
    }
    let run = |(b, mut p): (usize, Vec<&mut [f64]>)| f(b * block_rows, &mut p).err();
    let first_error = if rows < PARALLEL_ROWS {
        parts.into_iter().enumerate().find_map(run)
    } else {
        parts
            .into_par_iter()
            .enumerate()
            .filter_map(run)
            .min_by_key(|(i, _)| *i)
    };
    first_error.map_or(Ok(()), Err)
}
