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
    let bytes = crate::input::read_regular(path, crate::input::RECORDING_LIMIT)
        .map_err(|e| IoError::new(path, "cannot read the trajectory file", e))?;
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

/// What a CSV trajectory must be for [`read`] to give it back: joint
/// names that the header holds as they are, finite times in increasing
/// order, finite positions. A name with a comma, a double quote or a line
/// break would need RFC 4180 quoting, and one with surrounding white space
/// would be trimmed; such names are refused rather than quoted, so that
/// every line of the file stays plain comma-separated fields (ROS joint
/// names are identifiers; MCAP keeps any name).
pub(crate) fn check_writable(trajectory: &Trajectory, path: &Path) -> Result<(), TrajectoryError> {
    let bad = |message: String| TrajectoryError::Samples { path: path.to_path_buf(), message };
    for (i, name) in trajectory.names.iter().enumerate() {
        let special = name.chars().find(|c| matches!(c, ',' | '"' | '\n' | '\r'));
        if special.is_some() || name.trim() != name {
            let what = special.map_or("surrounding white space".to_string(), |c| format!("{c:?}"));
            return Err(TrajectoryError::JointNames {
                path: path.to_path_buf(),
                message: format!(
                    "joint {} is named {name:?}, which holds {what}: the header of a CSV trajectory \
                     (a run writes them) cannot hold that name; rename the joint (MCAP keeps any name)",
                    i + 1
                ),
            });
        }
    }
    let times = &trajectory.times;
    if let Some(i) = (0..times.len()).find(|&i| !times[i].is_finite() || (i > 0 && times[i] <= times[i - 1]))
    {
        return Err(bad(format!(
            "sample {} is at {} s; a CSV trajectory's times must be finite and increasing",
            i + 1,
            times[i]
        )));
    }
    crate::trajectory::check_positions(trajectory).map_err(bad)
}

/// Writes `trajectory` as CSV, atomically, with `durability`. Numbers are
/// written in their shortest form that reads back to the same `f64`
/// ([`push_number`]).
pub fn write(path: &Path, trajectory: &Trajectory, durability: Durability) -> Result<(), IoError> {
    atomic::write_file_with(path, durability, |w| {
        writeln!(w, "time,{}", trajectory.names.join(","))?;
        let mut row = String::new();
        for (i, t) in trajectory.times.iter().enumerate() {
            row.clear();
            push_number(&mut row, *t);
            for v in trajectory.positions.row(i).iter() {
                row.push(',');
                push_number(&mut row, *v);
            }
            row.push('\n');
            w.write_all(row.as_bytes())?;
        }
        Ok(())
    })
}

/// Appends `v` to `out` in the positional notation `format!("{v}")` uses
/// (`0.0000001`, `1e21` as 22 digits, `-0`, `2` for 2.0), with the
/// shortest digits that read back to the same `f64`. The digits come from
/// `zmij`, several times quicker than `Display`, whose float formatting
/// was the largest cost of writing a trajectory CSV. Where two shortest
/// digit strings are equally near `v` (e.g. 0.51834869384765625, a value
/// from an `f32` sensor), the last digit is the even one, as Python's
/// `repr` and serde_json choose; `Display` takes the upper one.
pub fn push_number(out: &mut String, v: f64) {
    if !v.is_finite() {
        out.push_str(&v.to_string());
        return;
    }
    let mut buffer = zmij::Buffer::new();
    let text = buffer.format_finite(v);
    // A byte scan: `split_once('e')`'s searcher cost as much as the digits.
    let Some((mantissa, exponent)) =
        text.bytes().position(|b| b == b'e').map(|e| (&text[..e], &text[e + 1..]))
    else {
        // Positional already; `Display` drops a trailing ".0".
        out.push_str(text.strip_suffix(".0").unwrap_or(text));
        return;
    };
    let exponent: i64 = exponent.parse().expect("zmij writes a decimal exponent");
    let (sign, mantissa) = mantissa.strip_prefix('-').map_or(("", mantissa), |m| ("-", m));
    // `d[.ddd]e<exponent>`: the point goes `exponent` places after the first digit.
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    let digits = digits.trim_end_matches('0');
    let point = 1 + exponent;
    out.push_str(sign);
    if point <= 0 {
        out.push_str("0.");
        (0..-point).for_each(|_| out.push('0'));
        out.push_str(digits);
    } else if point as usize >= digits.len() {
        out.push_str(digits);
        (digits.len()..point as usize).for_each(|_| out.push('0'));
    } else {
        let (whole, fraction) = digits.split_at(point as usize);
        out.push_str(whole);
        out.push('.');
        out.push_str(fraction);
    }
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

    /// `text` reads back to `v` and has the digits of `Display`'s shortest
    /// form, but for a tie of the last digit, which goes to the even one.
    fn check_number(v: f64, text: &str) -> Result<(), String> {
        let std = format!("{v}");
        let back: f64 = text.parse().map_err(|e| format!("{text:?}: {e}"))?;
        if v.is_nan() {
            return if text == "NaN" { Ok(()) } else { Err(format!("{text:?} for NaN")) };
        }
        if back.to_bits() != v.to_bits() {
            return Err(format!("{text:?} reads back as {back:e}, not {v:e}"));
        }
        if text == std {
            return Ok(());
        }
        // Only a tie: the same length, one less in the last digit, even.
        let (a, b) = (text.as_bytes(), std.as_bytes());
        let tie = a.len() == b.len()
            && a[..a.len() - 1] == b[..b.len() - 1]
            && a[a.len() - 1] + 1 == b[b.len() - 1]
            && a[a.len() - 1] % 2 == 0;
        if tie { Ok(()) } else { Err(format!("{text:?}, Display {std:?}")) }
    }

    fn written(v: f64) -> String {
        let mut out = String::new();
        push_number(&mut out, v);
        out
    }

    #[test]
    fn numbers_are_written_in_their_shortest_positional_form() {
        let edges = [
            0.0,
            -0.0,
            1.0,
            -2.0,
            0.1,
            1e-7,
            -1.5e-7,
            1e15,
            1e16,
            1.234e16,
            1e21,
            1e22,
            1.5e300,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            123456789.125,
            1.0 / 3.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for v in edges {
            assert_eq!(written(v), format!("{v}"), "{v:e}");
        }
        // A tie: 0.51834869384765625 exactly, as Python's repr writes it.
        let tie = 67941.0 / 131072.0;
        assert_eq!(written(tie), "0.5183486938476562");
        assert_eq!(format!("{tie}"), "0.5183486938476563");
        check_number(tie, "0.5183486938476562").unwrap();
        assert!(check_number(0.1, "0.10000000000000001").is_err(), "not the shortest");
    }

    proptest::proptest! {
        #[test]
        fn any_number_is_written_in_its_shortest_form(bits in proptest::prelude::any::<u64>()) {
            let v = f64::from_bits(bits);
            check_number(v, &written(v)).map_err(proptest::test_runner::TestCaseError::fail)?;
        }

        #[test]
        fn a_trajectory_sized_number_is_written_in_its_shortest_form(v in -1e3..1e3f64, scale in -12i32..4) {
            let v = v * 10f64.powi(scale);
            check_number(v, &written(v)).map_err(proptest::test_runner::TestCaseError::fail)?;
        }

        #[test]
        fn an_f32_sample_is_written_in_its_shortest_form(v in proptest::prelude::any::<f32>()) {
            let v = f64::from(v);
            check_number(v, &written(v)).map_err(proptest::test_runner::TestCaseError::fail)?;
        }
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
