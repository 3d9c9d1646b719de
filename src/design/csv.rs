//! CSV exports of fronts, hypervolume histories and sweeps, shared by the command line and the
//! service: one row per design, one column per objective, per variable (a simplex group as its
//! entries, `lengths[0]`, `lengths[1]`, …) and per coordinate of the tip. Numbers are written in
//! Rust's shortest form that reads back to the same f64 (`0.1`, `1e-300`), so nothing is lost.
//!
//! The tables are built from the JSON forms of the designs (`{"k", "variables", "objectives",
//! "tip"}`, as the front and result documents write them), so every caller exports the same way.

use serde_json::{Map, Value};

/// The media type of the exports.
pub const MEDIA_TYPE: &str = "text/csv; charset=utf-8";

/// Columns of a ranked design that come before its objectives, when the designs carry them.
const RANKING_COLUMNS: [&str; 3] = ["rank", "score", "tradeoff"];
const TIP_COLUMNS: [&str; 3] = ["x", "z", "angle_deg"];
const HISTORY_COLUMNS: [&str; 5] =
    ["generation", "evaluations", "hypervolume", "front_size", "elapsed_seconds"];

/// A front (or a ranked short list) of designs in the JSON form of the front documents:
/// `k` (when present), `rank`, `score` and `tradeoff` (when ranked), the objectives in the
/// order of `kinds`, the variables, and the tip.
pub fn front(kinds: &[String], designs: &[Value]) -> String {
    let first = designs.first();
    let has = |key: &str| first.is_some_and(|d| d.get(key).is_some());
    let mut table = Table::default();
    let ranking: Vec<&str> = RANKING_COLUMNS.iter().copied().filter(|c| has(c)).collect();
    let with_k = has("k");
    let variables = VariableColumns::of(first.and_then(|d| d.get("variables")));
    let with_tip = designs.iter().any(|d| d.get("tip").is_some_and(Value::is_object));
    table.columns.extend(ranking.iter().map(|c| c.to_string()));
    if with_k {
        table.columns.push("k".into());
    }
    table.columns.extend(kinds.iter().cloned());
    table.columns.extend(variables.names());
    if with_tip {
        table.columns.extend(TIP_COLUMNS.iter().map(|c| format!("tip.{c}")));
    }
    for design in designs {
        let mut row: Vec<Option<&Value>> = ranking.iter().map(|c| design.get(c)).collect();
        if with_k {
            row.push(design.get("k"));
        }
        row.extend(kinds.iter().map(|kind| design.get("objectives").and_then(|o| o.get(kind))));
        row.extend(variables.cells(design.get("variables")));
        if with_tip {
            row.extend(TIP_COLUMNS.iter().map(|c| design.get("tip").and_then(|t| t.get(c))));
        }
        table.push(row);
    }
    table.render()
}

/// The hypervolume history: one row per generation, with the columns the rows carry of
/// `generation`, `evaluations`, `hypervolume`, `front_size` and `elapsed_seconds`.
pub fn hypervolume_history(generations: &[Value]) -> String {
    let first = generations.first();
    let columns: Vec<&str> = HISTORY_COLUMNS
        .iter()
        .copied()
        .filter(|c| first.is_none_or(|g| g.get(c).is_some()))
        .collect();
    let mut table =
        Table { columns: columns.iter().map(|c| c.to_string()).collect(), ..Default::default() };
    for generation in generations {
        table.push(columns.iter().map(|c| generation.get(c)).collect());
    }
    table.render()
}

/// The hypervolume history of a result document (`"hypervolume": [h1, h2, …]`), numbered from
/// generation 1.
pub fn hypervolume_list(hypervolumes: &[f64]) -> String {
    let rows: Vec<Value> = hypervolumes
        .iter()
        .enumerate()
        .map(|(g, &h)| serde_json::json!({"generation": g + 1, "hypervolume": h}))
        .collect();
    hypervolume_history(&rows)
}

/// A sweep's designs from its result document: the label, each axis's value (a list as its
/// entries), the objectives, whether non-dominated, the tip, and why it failed.
pub fn sweep(result: &Value) -> String {
    let kinds: Vec<String> = strings(result.get("objectives"));
    let axes: Vec<(String, usize, bool)> = result
        .get("axes")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .map(|axis| {
            let name = axis.get("name").and_then(Value::as_str).unwrap_or_default().to_string();
            let values = axis.get("values").and_then(Value::as_array).cloned().unwrap_or_default();
            let listed = values.iter().any(Value::is_array);
            let width = values.iter().map(|v| v.as_array().map_or(1, Vec::len)).max().unwrap_or(1);
            (name, width, listed)
        })
        .collect();
    let mut table = Table::default();
    table.columns.push("label".into());
    for (name, width, listed) in &axes {
        if *listed {
            table.columns.extend((0..*width).map(|i| format!("{name}[{i}]")));
        } else {
            table.columns.push(name.clone());
        }
    }
    table.columns.extend(kinds.iter().cloned());
    table.columns.push("non_dominated".into());
    table.columns.extend(TIP_COLUMNS.iter().map(|c| format!("tip.{c}")));
    table.columns.push("failure".into());
    let designs = result.get("designs").and_then(Value::as_array).cloned().unwrap_or_default();
    for design in &designs {
        let mut row = vec![design.get("label")];
        for (name, width, listed) in &axes {
            let value = design.get("values").and_then(|v| v.get(name));
            if *listed {
                row.extend((0..*width).map(|i| value.and_then(|v| v.get(i))));
            } else {
                row.push(value);
            }
        }
        row.extend(kinds.iter().map(|kind| design.get("objectives").and_then(|o| o.get(kind))));
        row.push(design.get("non_dominated"));
        row.extend(TIP_COLUMNS.iter().map(|c| design.get("tip").and_then(|t| t.get(c))));
        row.push(design.get("failure"));
        table.push(row);
    }
    table.render()
}

/// Reads CSV text (RFC 4180: quoted fields may hold commas, quotes and line breaks) into rows of
/// fields.
pub fn read(text: &str) -> Result<Vec<Vec<String>>, String> {
    let mut rows = Vec::new();
    let mut row = Vec::new();
    let mut field = String::new();
    let mut chars = text.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (true, c) => field.push(c),
            (false, '"') if field.is_empty() => quoted = true,
            (false, ',') => row.push(std::mem::take(&mut field)),
            (false, '\r') if chars.peek() == Some(&'\n') => {}
            (false, '\n') => {
                row.push(std::mem::take(&mut field));
                rows.push(std::mem::take(&mut row));
            }
            (false, c) => field.push(c),
        }
    }
    if quoted {
        return Err("CSV: a quoted field is not closed".into());
    }
    if !field.is_empty() || !row.is_empty() {
        row.push(field);
        rows.push(row);
    }
    Ok(rows)
}

/// A number as the exports write it: Rust's shortest representation that parses back to the
/// same bits (`{:?}` switches to exponents for very small and very large magnitudes).
pub fn number(value: f64) -> String {
    format!("{value:?}")
}

#[derive(Default)]
struct Table {
    columns: Vec<String>,
    rows: Vec<String>,
}

impl Table {
    fn push(&mut self, cells: Vec<Option<&Value>>) {
        let cells: Vec<String> = cells.into_iter().map(cell).collect();
        self.rows.push(cells.join(","));
    }

    fn render(self) -> String {
        let header: Vec<String> = self.columns.iter().map(|c| text(c)).collect();
        let mut out = header.join(",");
        out.push('\n');
        for row in self.rows {
            out.push_str(&row);
            out.push('\n');
        }
        out
    }
}

fn cell(value: Option<&Value>) -> String {
    match value {
        None | Some(Value::Null) => String::new(),
        Some(Value::Bool(b)) => b.to_string(),
        Some(Value::Number(n)) if n.is_f64() => number(n.as_f64().unwrap_or(f64::NAN)),
        Some(Value::Number(n)) => n.to_string(),
        Some(Value::String(s)) => text(s),
        Some(other) => text(&other.to_string()),
    }
}

/// A text field, quoted when it holds a separator, a quote, a line break or edge spaces.
fn text(s: &str) -> String {
    let needs_quotes = s.contains([',', '"', '\n', '\r']) || s.trim() != s;
    if needs_quotes {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn strings(value: Option<&Value>) -> Vec<String> {
    value
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .filter_map(|v| v.as_str().map(String::from))
        .collect()
}

/// The variable columns of a front: a number as its name, a list (a simplex group) as its
/// entries.
struct VariableColumns {
    /// Name and, for a list, its length.
    variables: Vec<(String, Option<usize>)>,
}

impl VariableColumns {
    fn of(variables: Option<&Value>) -> Self {
        let empty = Map::new();
        let variables = variables.and_then(Value::as_object).unwrap_or(&empty);
        Self {
            variables: variables
                .iter()
                .map(|(name, value)| (name.clone(), value.as_array().map(Vec::len)))
                .collect(),
        }
    }

    fn names(&self) -> Vec<String> {
        let mut names = Vec::new();
        for (name, width) in &self.variables {
            match width {
                None => names.push(name.clone()),
                Some(width) => names.extend((0..*width).map(|i| format!("{name}[{i}]"))),
            }
        }
        names
    }

    fn cells<'a>(&self, variables: Option<&'a Value>) -> Vec<Option<&'a Value>> {
        let mut cells = Vec::new();
        for (name, width) in &self.variables {
            let value = variables.and_then(|v| v.get(name));
            match width {
                None => cells.push(value),
                Some(width) => cells.extend((0..*width).map(|i| value.and_then(|v| v.get(i)))),
            }
        }
        cells
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// Numbers that a shorter or a fixed-precision form would change.
    const TRICKY: [f64; 8] = [
        1.0 / 3.0,
        0.1 + 0.2,
        1e-300,
        5e-324,
        f64::MIN_POSITIVE,
        -0.0,
        123_456_789.123_456_79,
        f64::MAX,
    ];

    #[test]
    fn a_front_reads_back_to_the_same_bits() {
        let kinds = vec!["shape".to_string(), "cost".to_string()];
        let designs: Vec<Value> = TRICKY
            .chunks(2)
            .enumerate()
            .map(|(k, pair)| {
                json!({
                    "k": k,
                    "variables": {"M2": pair[1], "lengths": [pair[0], pair[1], 0.25]},
                    "objectives": {"shape": pair[0], "cost": pair[1]},
                    "tip": {"x": pair[1], "z": pair[0], "angle_deg": -80.06},
                })
            })
            .collect();
        let rows = read(&front(&kinds, &designs)).unwrap();
        assert_eq!(
            rows[0],
            [
                "k",
                "shape",
                "cost",
                "M2",
                "lengths[0]",
                "lengths[1]",
                "lengths[2]",
                "tip.x",
                "tip.z",
                "tip.angle_deg"
            ]
        );
        assert_eq!(rows.len(), 1 + designs.len());
        for (row, pair) in rows[1..].iter().zip(TRICKY.chunks(2)) {
            let numbers: Vec<f64> = row.iter().map(|c| c.parse().unwrap()).collect();
            let expected = [pair[0], pair[1], pair[1], pair[0], pair[1], 0.25, pair[1], pair[0]];
            for (got, want) in numbers[1..9].iter().zip(expected) {
                assert_eq!(got.to_bits(), want.to_bits(), "{got:?} against {want:?}");
            }
        }
        assert_eq!(rows[3][0], "2");
    }

    #[test]
    fn a_ranked_front_leads_with_its_rank() {
        let kinds = vec!["cost".to_string()];
        let designs = [
            json!({"rank": 1, "score": 0.5, "tradeoff": null, "k": 7, "objectives": {"cost": 2.0}}),
        ];
        let rows = read(&front(&kinds, &designs)).unwrap();
        assert_eq!(
            rows,
            [vec!["rank", "score", "tradeoff", "k", "cost"], vec!["1", "0.5", "", "7", "2.0"]]
        );
    }

    #[test]
    fn a_history_and_a_sweep_keep_every_column() {
        let rows = read(&hypervolume_list(&[TRICKY[0], TRICKY[2]])).unwrap();
        assert_eq!(
            rows,
            [vec!["generation", "hypervolume"], vec!["1", &number(TRICKY[0])], vec!["2", "1e-300"]]
        );
        assert_eq!(rows[1][1].parse::<f64>().unwrap().to_bits(), TRICKY[0].to_bits());
        let sweep_result = json!({
            "objectives": ["shape"],
            "axes": [{"name": "M", "values": [0.6, 0.8]}, {"name": "Yp", "values": [[0.1, 0.2], [0.3, 0.4]]}],
            "designs": [
                {"label": "M=0.6 Yp=a, \"b\"", "values": {"M": 0.6, "Yp": [0.1, 0.2]}, "objectives": {"shape": TRICKY[1]},
                 "non_dominated": true, "tip": {"x": 1.0, "z": 2.0, "angle_deg": 3.0}},
                {"label": "M=0.8", "values": {"M": 0.8, "Yp": [0.3, 0.4]}, "non_dominated": false, "failure": "no convergence"},
            ],
        });
        let rows = read(&sweep(&sweep_result)).unwrap();
        assert_eq!(
            rows[0],
            [
                "label",
                "M",
                "Yp[0]",
                "Yp[1]",
                "shape",
                "non_dominated",
                "tip.x",
                "tip.z",
                "tip.angle_deg",
                "failure"
            ]
        );
        assert_eq!(rows[1][0], "M=0.6 Yp=a, \"b\"", "quoted text reads back");
        assert_eq!(rows[1][4].parse::<f64>().unwrap().to_bits(), TRICKY[1].to_bits());
        assert_eq!(
            rows[2],
            ["M=0.8", "0.8", "0.3", "0.4", "", "false", "", "", "", "no convergence"]
        );
    }
}
