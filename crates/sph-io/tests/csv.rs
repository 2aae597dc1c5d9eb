//! CSV series: writer checks, comment skipping, errors naming file and line.

use sph_io::{read_csv, read_csv_str, CsvWriter, IoError};

#[test]
fn rows_are_readable_while_writing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("front.csv");
    let mut w =
        CsvWriter::create_with_comments(&path, &["dam break, a = 0.057 m"], &["t", "front"])
            .unwrap();
    w.write_row(&[0.0, 0.057]).unwrap();
    w.write_row(&[0.1, 1.0 / 3.0]).unwrap();
    // Still open: the rows are on disk already.
    let t = read_csv(&path).unwrap();
    assert_eq!(t.header, ["t", "front"]);
    assert_eq!(t.rows, vec![vec![0.0, 0.057], vec![0.1, 1.0 / 3.0]]);
    assert_eq!(t.column("front"), Some(vec![0.057, 1.0 / 3.0]));
    assert_eq!(t.column("missing"), None);
    assert_eq!(w.rows(), 2);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.starts_with("# dam break, a = 0.057 m\nt,front\n"),
        "{text}"
    );
}

#[test]
fn row_length_must_match_header() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.csv");
    let mut w = CsvWriter::create(&path, &["t", "a", "b"]).unwrap();
    w.write_row(&[1.0, 2.0, 3.0]).unwrap();
    match w.write_row(&[1.0, 2.0]) {
        Err(IoError::RowLength {
            path: p,
            row,
            expected,
            found,
        }) => {
            assert_eq!(p, path);
            assert_eq!((row, expected, found), (2, 3, 2));
        }
        other => panic!("expected RowLength, got {other:?}"),
    }
    // Nothing of the bad row was written.
    assert_eq!(read_csv(&path).unwrap().rows.len(), 1);
    assert!(CsvWriter::create(&path, &[]).is_err());
    assert!(CsvWriter::create(&path, &["a,b"]).is_err());
    assert!(CsvWriter::create(&path, &["a", " "]).is_err());
}

#[test]
fn comments_and_blank_lines_are_skipped() {
    let text =
        "# source: somewhere\n# T = t sqrt(2g/a)\n\nT,Z\n0.0,1.0\n# midway note\n 0.41 , 1.11 \n\n";
    let t = read_csv_str(text).unwrap();
    assert_eq!(t.header, ["T", "Z"]);
    assert_eq!(t.rows, vec![vec![0.0, 1.0], vec![0.41, 1.11]]);
    assert_eq!(t.column_at(1), Some(vec![1.0, 1.11]));
}

#[test]
fn bad_number_names_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.csv");
    std::fs::write(&path, "# c\nt,p\n0,1\n0.5,abc\n").unwrap();
    let err = read_csv(&path).unwrap_err();
    match &err {
        IoError::Parse { line, .. } => assert_eq!(*line, 4),
        other => panic!("expected Parse, got {other:?}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("bad.csv:4"), "{msg}");
    assert!(msg.contains("`p`") && msg.contains("abc"), "{msg}");

    let err = read_csv_str("t,p\n1,2,3\n").unwrap_err().to_string();
    assert!(err.contains("<string>:2"), "{err}");
    let err = read_csv_str("# only a comment\n").unwrap_err().to_string();
    assert!(err.contains("no header"), "{err}");
    let err = read_csv(dir.path().join("nope.csv"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("nope.csv"), "{err}");
}

#[test]
fn special_values_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.csv");
    let mut w = CsvWriter::create(&path, &["x"]).unwrap();
    let values = [f64::NAN, f64::INFINITY, -0.0, 1e-320, 6.02214076e23];
    for v in values {
        w.write_row(&[v]).unwrap();
    }
    let back = read_csv(&path).unwrap().column("x").unwrap();
    assert!(back[0].is_nan());
    for (a, b) in back[1..].iter().zip(&values[1..]) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
}
