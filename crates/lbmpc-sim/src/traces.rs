//! `--traces`: every episode's full trace, streamed to `.npy` files (numpy's
//! format, version 1.0, little-endian, C order) as the episodes are folded
//! in, never held in memory:
//!
//! - `traces/x.npy`: float64, shape (E, T+1, n), x_t of every episode;
//! - `traces/x_norm.npy`, `traces/est_err.npy`: float64, shape (E, T+1);
//! - `traces/mpc.npy`: bool, shape (E, T+1), whether u_t came from the MPC law.
//!
//! A diverged episode's steps from its divergence on are NaN (and `false`
//! in `mpc.npy`). `numpy.load(path, mmap_mode="r")` reads them lazily.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::episode::EpisodeTrace;
use crate::error::{Result, SimError};

/// The header of a `.npy` file of `descr` with `shape`, padded so the data
/// starts at a multiple of 64 bytes.
fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let shape = if dims.len() == 1 { format!("({},)", dims[0]) } else { format!("({})", dims.join(", ")) };
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    let unpadded = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// The four trace files of a run, open for appending episodes in order.
pub struct TraceWriter {
    files: Vec<(PathBuf, BufWriter<File>)>,
    steps: usize,
    n: usize,
}

impl TraceWriter {
    /// Creates `dir/{x,x_norm,est_err,mpc}.npy` for `episodes` episodes of
    /// `steps` steps with n states.
    pub fn create(dir: &Path, episodes: usize, steps: usize, n: usize) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir, "cannot create the traces folder", e))?;
        let t1 = steps + 1;
        let mut files = Vec::new();
        for (name, descr, shape) in [
            ("x.npy", "<f8", vec![episodes, t1, n]),
            ("x_norm.npy", "<f8", vec![episodes, t1]),
            ("est_err.npy", "<f8", vec![episodes, t1]),
            ("mpc.npy", "|b1", vec![episodes, t1]),
        ] {
            let path = dir.join(name);
            let file = File::create(&path).map_err(|e| SimError::io(&path, "cannot write", e))?;
            let mut w = BufWriter::with_capacity(1 << 16, file);
            w.write_all(&npy_header(descr, &shape)).map_err(|e| SimError::io(&path, "cannot write", e))?;
            files.push((path, w));
        }
        Ok(Self { files, steps, n })
    }

    /// Appends the next episode.
    pub fn append(&mut self, trace: &EpisodeTrace) -> Result<()> {
        let (t1, n) = (self.steps + 1, self.n);
        let recorded = trace.x_norm.len();
        let pad = |w: &mut BufWriter<File>, values: &[f64], len: usize| -> std::io::Result<()> {
            for v in values {
                w.write_all(&v.to_le_bytes())?;
            }
            for _ in values.len()..len {
                w.write_all(&f64::NAN.to_le_bytes())?;
            }
            Ok(())
        };
        let [x, xn, err, mpc] = &mut self.files[..] else { unreachable!("four files") };
        let io = |p: &Path, e| SimError::io(p, "cannot write", e);
        pad(&mut x.1, &trace.x, t1 * n).map_err(|e| io(&x.0, e))?;
        pad(&mut xn.1, &trace.x_norm, t1).map_err(|e| io(&xn.0, e))?;
        pad(&mut err.1, &trace.est_err, t1).map_err(|e| io(&err.0, e))?;
        let mut flags: Vec<u8> = trace.mpc.iter().map(|&b| u8::from(b)).collect();
        flags.resize(t1.max(recorded), 0);
        mpc.1.write_all(&flags[..t1]).map_err(|e| io(&mpc.0, e))
    }

    /// Flushes the files.
    pub fn finish(mut self) -> Result<()> {
        for (path, w) in &mut self.files {
            w.flush().map_err(|e| SimError::io(path, "cannot write", e))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_headers_are_aligned_and_name_the_shape() {
        for shape in [vec![3, 4, 2], vec![7, 1], vec![1]] {
            let h = npy_header("<f8", &shape);
            assert_eq!(h.len() % 64, 0);
            assert!(h.starts_with(b"\x93NUMPY\x01\x00") && h.ends_with(b"\n"));
            let text = String::from_utf8_lossy(&h[10..]).into_owned();
            assert!(text.contains("'descr': '<f8'") && text.contains("'fortran_order': False"), "{text}");
        }
        assert!(String::from_utf8_lossy(&npy_header("<f8", &[3, 4, 2])).contains("'shape': (3, 4, 2)"));
        assert!(String::from_utf8_lossy(&npy_header("|b1", &[5])).contains("'shape': (5,)"));
    }
}
