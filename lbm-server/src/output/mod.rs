//! Files a run writes: VTK frames, the history CSV, the grain loads and the run summary,
//! all in SI units.

pub mod grains;
pub mod history;
pub mod si;
pub mod summary;
pub mod vtk;

pub use si::SiDiagnostics;

/// A CSV file with `columns` as its header: created (truncated), or with `append` kept and
/// added to when it already holds something (a resumed run: the rows an interrupted run wrote
/// after its checkpoint stay, its time then restarts).
pub fn open_csv(path: &std::path::Path, columns: &[&str], append: bool) -> std::io::Result<std::fs::File> {
    use std::io::Write;
    let keep = append && std::fs::metadata(path).is_ok_and(|m| m.len() > 0);
    let mut file = if keep { std::fs::OpenOptions::new().append(true).open(path)? } else { std::fs::File::create(path)? };
    if !keep {
        writeln!(file, "{}", columns.join(","))?;
    }
    Ok(file)
}
