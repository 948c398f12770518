//! The CSV files of a run (history.csv, grains.csv): a header of column names, then rows
//! written and flushed as they come, so that a run that dies keeps every row up to its last
//! write; and for a resumed run, the rows up to its checkpoint and nothing after.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// One CSV file being written.
pub struct CsvFile {
    file: File,
    path: PathBuf,
    rows: u64,
}

impl CsvFile {
    /// The file with `columns` as its header (output::csv::open_csv).
    pub fn open(path: &Path, columns: &[&str], resumed_at: Option<u64>) -> io::Result<CsvFile> {
        Ok(CsvFile { file: open_csv(path, columns, resumed_at)?, path: path.to_path_buf(), rows: 0 })
    }

    /// Write `text` (`rows` whole lines) in one write and flush it: a crash cannot leave
    /// half a line behind more often than the OS does.
    pub fn write_rows(&mut self, text: &str, rows: u64) -> io::Result<()> {
        self.file.write_all(text.as_bytes())?;
        self.file.flush()?;
        self.rows += rows;
        Ok(())
    }

    /// Rows written by this writer (not those kept from before a resume).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// A value as the CSV files write it: 10 significant digits.
pub fn push_value(line: &mut String, v: f64) {
    use std::fmt::Write as _;
    let _ = write!(line, ",{v:.9e}");
}

/// A CSV file with `columns` as its header: created (truncated), or, for a run resumed at
/// step `resumed_at`, kept up to that step (`keep_rows_through`) and added to when it already
/// holds something.
fn open_csv(path: &Path, columns: &[&str], resumed_at: Option<u64>) -> io::Result<File> {
    if let Some(step) = resumed_at {
        keep_rows_through(path, step)?;
    }
    let keep = resumed_at.is_some() && std::fs::metadata(path).is_ok_and(|m| m.len() > 0);
    let mut file = if keep { std::fs::OpenOptions::new().append(true).open(path)? } else { File::create(path)? };
    if !keep {
        writeln!(file, "{}", columns.join(","))?;
    }
    Ok(file)
}

/// Drop the rows of a CSV of this module whose step (the first column) is after `step`, and
/// a last line cut short: a run resumed from its checkpoint at `step` writes those rows
/// again, so they would otherwise appear twice. A missing file is left alone.
fn keep_rows_through(path: &Path, step: u64) -> io::Result<()> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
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
