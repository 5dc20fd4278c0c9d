//! CSV trajectories: a header `time,<joint names...>`, then one row a
//! sample with the time in seconds and positions in rad.

use crate::atomic::{self, Durability, IoError};
use crate::trajectory::{Trajectory, TrajectoryError};
use nalgebra::DMatrix;
use std::io::Write;
use std::path::Path;

/// Reads a CSV trajectory. Empty lines are skipped; every other row must
/// have one finite number per header field, with strictly increasing times.
pub fn read(path: &Path) -> Result<Trajectory, TrajectoryError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::new(path, "cannot read the trajectory file", e))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        csv_error(path, line_of(e.as_bytes(), e.utf8_error().valid_up_to()), None, "not UTF-8 text".into())
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty());
    let (header_line, header) = lines.next().ok_or_else(|| {
        csv_error(path, 1, None, "empty file, expected a header `time,<joint names>`".into())
    })?;
    let names = parse_header(path, header_line, header)?;
    let width = names.len() + 1;
    let (mut times, mut values) = (Vec::new(), Vec::new());
    for (line, row) in lines {
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        if fields.len() != width {
            return Err(csv_error(
                path,
                line,
                None,
                format!("row has {} fields, expected {width} (time,{})", fields.len(), names.join(",")),
            ));
        }
        let numbers = fields
            .iter()
            .enumerate()
            .map(|(c, f)| parse_number(path, line, c, f, if c == 0 { "time" } else { &names[c - 1] }))
            .collect::<Result<Vec<_>, _>>()?;
        if let Some(&last) = times.last()
            && numbers[0] <= last
        {
            return Err(csv_error(
                path,
                line,
                Some(1),
                format!("time {} is not after the previous row's {last}", numbers[0]),
            ));
        }
        times.push(numbers[0]);
        values.extend_from_slice(&numbers[1..]);
    }
    if times.is_empty() {
        return Err(csv_error(path, header_line, None, "no samples after the header".into()));
    }
    let positions = DMatrix::from_row_slice(times.len(), names.len(), &values);
    Ok(Trajectory { names, times, positions })
}

fn parse_header(path: &Path, line: usize, header: &str) -> Result<Vec<String>, TrajectoryError> {
    let fields: Vec<&str> = header.split(',').map(str::trim).collect();
    if fields[0] != "time" {
        return Err(csv_error(
            path,
            line,
            Some(1),
            format!("header starts with {:?}, expected `time,<joint names>`", fields[0]),
        ));
    }
    if fields.len() < 2 {
        return Err(csv_error(
            path,
            line,
            None,
            "header has no joint columns, expected `time,<joint names>`".into(),
        ));
    }
    let names: Vec<String> = fields[1..].iter().map(|s| s.to_string()).collect();
    for (i, name) in names.iter().enumerate() {
        if name.is_empty() {
            return Err(csv_error(path, line, Some(i + 2), "empty joint name in the header".into()));
        }
        if names[..i].contains(name) {
            return Err(csv_error(
                path,
                line,
                Some(i + 2),
                format!("joint {name:?} appears twice in the header"),
            ));
        }
    }
    Ok(names)
}

fn parse_number(
    path: &Path,
    line: usize,
    column: usize,
    field: &str,
    name: &str,
) -> Result<f64, TrajectoryError> {
    match field.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(csv_error(
            path,
            line,
            Some(column + 1),
            format!("{name}: expected a finite number, got {field:?}"),
        )),
    }
}

fn csv_error(path: &Path, line: usize, column: Option<usize>, message: String) -> TrajectoryError {
    TrajectoryError::Csv { path: path.to_path_buf(), line, column, message }
}

fn line_of(bytes: &[u8], offset: usize) -> usize {
    1 + bytes[..offset].iter().filter(|b| **b == b'\n').count()
}

/// Writes `trajectory` as CSV, atomically, with `durability`. Numbers are
/// written in their shortest form that reads back to the same `f64`.
pub fn write(path: &Path, trajectory: &Trajectory, durability: Durability) -> Result<(), IoError> {
    atomic::write_file_with(path, durability, |w| {
        writeln!(w, "time,{}", trajectory.names.join(","))?;
        for (i, t) in trajectory.times.iter().enumerate() {
            write!(w, "{t}")?;
            for v in trajectory.positions.row(i).iter() {
                write!(w, ",{v}")?;
            }
            writeln!(w)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_text(text: &str) -> Result<Trajectory, TrajectoryError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        std::fs::write(&path, text).unwrap();
        read(&path).map_err(|e| {
            let TrajectoryError::Csv { line, column, message, .. } = e else { panic!("{e}") };
            TrajectoryError::Csv { path: "t.csv".into(), line, column, message }
        })
    }

    #[test]
    fn round_trip_is_exact() {
        let q = DMatrix::from_fn(7, 2, |i, j| (i as f64 * 0.1).sin() / (j as f64 + 3.0));
        let t = Trajectory::at_rate(vec!["j1".into(), "j2".into()], q, 480.0);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        write(&path, &t, Durability::Synced).unwrap();
        assert_eq!(read(&path).unwrap(), t);
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = read_text("time,a\n0,1\n0.1,x\n").unwrap_err().to_string();
        assert_eq!(e, "t.csv:3:2: a: expected a finite number, got \"x\"");
        let e = read_text("t,a\n0,1\n").unwrap_err().to_string();
        assert!(e.starts_with("t.csv:1:1: header starts with \"t\""), "{e}");
        let e = read_text("time,a,b\n0,1,2\n\n0.1,1\n").unwrap_err().to_string();
        assert_eq!(e, "t.csv:4: row has 2 fields, expected 3 (time,a,b)");
        let e = read_text("time,a\n0,1\n0,2\n").unwrap_err().to_string();
        assert!(e.starts_with("t.csv:3:1: time 0 is not after"), "{e}");
        let e = read_text("time,a\n0,inf\n").unwrap_err().to_string();
        assert!(e.starts_with("t.csv:2:2:"), "{e}");
    }

    #[test]
    fn accepts_crlf_bom_and_blank_lines() {
        let t = read_text("\u{feff}time, a\r\n0, 1\r\n\r\n0.5,2\r\n").unwrap();
        assert_eq!(t.names, vec!["a"]);
        assert_eq!(t.times, vec![0.0, 0.5]);
        assert_eq!(t.positions[(1, 0)], 2.0);
    }
}
