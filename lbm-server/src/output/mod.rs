//! Files a run writes: VTK frames, the history CSV, the grain loads and the run summary,
//! all in SI units; and the checkpoint file a run or a session continues from.

pub mod checkpoint;
pub mod grains;
pub mod history;
pub mod si;
pub mod summary;
pub mod vtk;

pub use si::SiDiagnostics;

/// A CSV file with `columns` as its header: created (truncated), or, for a run resumed at
/// step `resumed_at`, kept up to that step (`keep_rows_through`) and added to when it already
/// holds something.
pub fn open_csv(path: &std::path::Path, columns: &[&str], resumed_at: Option<u64>) -> std::io::Result<std::fs::File> {
    use std::io::Write;
    if let Some(step) = resumed_at {
        keep_rows_through(path, step)?;
    }
    let keep = resumed_at.is_some() && std::fs::metadata(path).is_ok_and(|m| m.len() > 0);
    let mut file = if keep { std::fs::OpenOptions::new().append(true).open(path)? } else { std::fs::File::create(path)? };
    if !keep {
        writeln!(file, "{}", columns.join(","))?;
    }
    Ok(file)
}

/// Drop the rows of a CSV of this module whose step (the first column) is after `step`, and
/// a last line cut short: a run resumed from its checkpoint at `step` writes those rows
/// again, so they would otherwise appear twice. A missing file is left alone.
fn keep_rows_through(path: &std::path::Path, step: u64) -> std::io::Result<()> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e),
    };
    let mut kept = String::with_capacity(text.len());
    for (i, line) in text.split_inclusive('\n').enumerate() {
        let whole = line.ends_with('\n');
        let before = line.split(',').next().and_then(|s| s.parse::<u64>().ok()).is_some_and(|s| s <= step);
        if whole && (i == 0 || before) {
            kept.push_str(line);
        }
    }
    if kept.len() != text.len() {
        let tmp = path.with_extension("csv.tmp");
        std::fs::write(&tmp, &kept)?;
        std::fs::rename(&tmp, path)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn rows_after_the_step_and_a_cut_line_go() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("h.csv");
        std::fs::write(&p, "step,x\n0,1.0\n10,2.0\n20,3.0\n30,4.").expect("write");
        super::keep_rows_through(&p, 10).expect("keep");
        assert_eq!(std::fs::read_to_string(&p).expect("read"), "step,x\n0,1.0\n10,2.0\n");
        super::keep_rows_through(&dir.path().join("absent.csv"), 3).expect("a missing file is fine");
    }
}
