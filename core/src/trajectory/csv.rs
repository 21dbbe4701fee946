//! Demonstrations as CSV: reading (with located errors) and writing.

use crate::error::{Error, Result};

use super::*;

/// Reads demonstrations from CSV with the header `demo,stroke,t,x,y[,z…][,pressure]`.
///
/// Rows are grouped by `(demo, stroke)` in the order the ids first appear
/// (in linear time); the position columns are every column after `t` except
/// `pressure`, whose field may be empty for strokes without pressure. Errors
/// name the row and column (or the demo and stroke ids).
pub fn read_csv(reader: impl std::io::Read) -> Result<Vec<Demonstration>> {
    let mut csv = ::csv::ReaderBuilder::new()
        .trim(::csv::Trim::All)
        .from_reader(reader);
    let header = csv
        .headers()
        .map_err(|e| Error::Csv(e.to_string()))?
        .clone();
    let names: Vec<&str> = header.iter().collect();
    if names.len() < 4 || names[0] != "demo" || names[1] != "stroke" || names[2] != "t" {
        return Err(Error::Csv(format!(
            "the header must start with demo,stroke,t and have at least one coordinate, got `{}`",
            names.join(",")
        )));
    }
    let pressure_col = names.iter().position(|n| *n == "pressure");
    let coord_cols: Vec<usize> = (3..names.len())
        .filter(|c| Some(*c) != pressure_col)
        .collect();
    if coord_cols.is_empty() {
        return Err(Error::Csv("no coordinate columns after `t`".into()));
    }
    let dim = coord_cols.len();

    struct Pending {
        times: Vec<f64>,
        positions: Vec<f64>,
        pressure: Vec<f64>,
    }
    let mut demos: Vec<(String, Vec<(String, Pending)>)> = Vec::new();
    // Where each demo id, and each (demo, stroke) id pair, sits in `demos`.
    let mut demo_slots: std::collections::HashMap<String, usize> = Default::default();
    let mut stroke_slots: std::collections::HashMap<(usize, String), usize> = Default::default();
    for (line, record) in csv.records().enumerate() {
        let record = record.map_err(|e| Error::Csv(e.to_string()))?;
        let row = line + 2; // 1-based, after the header
        let number = |c: usize| -> Result<f64> {
            let field = record.get(c).unwrap_or("");
            match field.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(Error::Csv(format!(
                    "row {row}, column `{}`: `{field}` is not a finite number",
                    names[c]
                ))),
                Err(_) => Err(Error::Csv(format!(
                    "row {row}, column `{}`: `{field}` is not a number",
                    names[c]
                ))),
            }
        };
        let demo_id = record.get(0).unwrap_or("").to_owned();
        let stroke_id = record.get(1).unwrap_or("").to_owned();
        let demo_index = *demo_slots.entry(demo_id.clone()).or_insert_with(|| {
            demos.push((demo_id, Vec::new()));
            demos.len() - 1
        });
        let strokes = &mut demos[demo_index].1;
        let stroke_index = *stroke_slots
            .entry((demo_index, stroke_id.clone()))
            .or_insert_with(|| {
                strokes.push((
                    stroke_id,
                    Pending {
                        times: Vec::new(),
                        positions: Vec::new(),
                        pressure: Vec::new(),
                    },
                ));
                strokes.len() - 1
            });
        let t = number(2)?;
        let mut coords = Vec::with_capacity(dim);
        for &c in &coord_cols {
            coords.push(number(c)?);
        }
        let pending = &mut strokes[stroke_index].1;
        pending.times.push(t);
        pending.positions.extend(coords);
        if let Some(c) = pressure_col {
            // An empty field: this stroke has no pressure.
            if !record.get(c).unwrap_or("").is_empty() {
                pending.pressure.push(number(c)?);
            }
        }
    }
    if demos.is_empty() {
        return Err(Error::Csv(
            "the file has a header but no rows of samples".into(),
        ));
    }
    demos
        .into_iter()
        .map(|(demo_id, strokes)| {
            let strokes = strokes
                .into_iter()
                .map(|(stroke_id, p)| {
                    let located = |e: Error| {
                        Error::Csv(format!("demo `{demo_id}`, stroke `{stroke_id}`: {e}"))
                    };
                    let n = p.times.len();
                    let s = Stroke::new(dim, p.times, p.positions).map_err(located)?;
                    match p.pressure.len() {
                        0 => Ok(s),
                        k if k == n => s.with_pressure(p.pressure).map_err(located),
                        k => Err(located(Error::Csv(format!(
                            "{k} of its {n} rows have a pressure: all or none must"
                        )))),
                    }
                })
                .collect::<Result<Vec<_>>>()?;
            Demonstration::new(strokes)
        })
        .collect()
}

/// Writes demonstrations as CSV (`demo,stroke,t,x,y[,z…][,pressure]`, ids from
/// 0). Coordinates beyond three are named `x3`, `x4`, …; a `pressure` column
/// is written when any stroke has pressure (empty for strokes without).
pub fn write_csv(demos: &[Demonstration], writer: impl std::io::Write) -> Result<()> {
    let first = demos.first().ok_or(Error::NoDemonstrations)?;
    let dim = first.dim();
    if let Some(bad) = demos.iter().find(|d| d.dim() != dim) {
        return Err(Error::DimensionMismatch {
            expected: dim,
            got: bad.dim(),
        });
    }
    let with_pressure = demos
        .iter()
        .any(|d| d.strokes().iter().any(|s| s.pressure().is_some()));
    let mut header = vec!["demo".to_owned(), "stroke".to_owned(), "t".to_owned()];
    header.extend((0..dim).map(|k| match k {
        0 => "x".to_owned(),
        1 => "y".to_owned(),
        2 => "z".to_owned(),
        _ => format!("x{k}"),
    }));
    if with_pressure {
        header.push("pressure".to_owned());
    }
    let mut csv = ::csv::Writer::from_writer(writer);
    let err = |e: ::csv::Error| Error::Csv(e.to_string());
    csv.write_record(&header).map_err(err)?;
    for (d, demo) in demos.iter().enumerate() {
        for (s, stroke) in demo.strokes().iter().enumerate() {
            for i in 0..stroke.len() {
                let mut record = vec![
                    d.to_string(),
                    s.to_string(),
                    format!("{}", stroke.times()[i]),
                ];
                record.extend(stroke.point(i).iter().map(|v| format!("{v}")));
                if with_pressure {
                    record.push(
                        stroke
                            .pressure()
                            .map_or(String::new(), |p| format!("{}", p[i])),
                    );
                }
                csv.write_record(&record).map_err(err)?;
            }
        }
    }
    csv.flush().map_err(|e| Error::Csv(e.to_string()))
}
