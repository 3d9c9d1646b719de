//! A generation's front in storage: the designs' points, objective values and outputs (the
//! design problem's tip) as little-endian f64s in one blob (exact, and a tenth of the size of
//! JSON with names); the names come from the job's layout when the front is served.
//!
//! Two layouts decode: version 2 (`MAGIC`, then rows, width, objectives, outputs as u32) and the
//! first one, without a version or outputs (rows, width, objectives), whose rows decode with no
//! outputs.

/// The designs of one front, ordered by the first objective (so `k` is stable).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrontMatrix {
    pub rows: Vec<FrontRow>,
}

/// One design: its flat point, its objective values and its outputs (empty if not kept).
#[derive(Debug, Clone, PartialEq)]
pub struct FrontRow {
    pub x: Vec<f64>,
    pub objectives: Vec<f64>,
    pub outputs: Vec<f64>,
}

/// `b"BF\x02\0"`: read as the first layout's row count it is 149,058, more designs than a front
/// holds under the limits (population ≤ 10,000), and a first-layout blob must also match its length.
const MAGIC: [u8; 4] = *b"BF\x02\0";
const HEADER_V1: usize = 12;
const HEADER_V2: usize = 20;

/// Why a stored front does not decode.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrontError {
    #[error("front: truncated header")]
    TruncatedHeader,
    #[error(
        "front: {bytes} bytes do not hold {count} rows of {width} + {objectives} + {outputs} \
         numbers"
    )]
    Length { bytes: usize, count: usize, width: usize, objectives: usize, outputs: usize },
}

impl FrontMatrix {
    /// Sorts by objectives, then point, bit-exactly (a total order, so the same front always
    /// gets the same `k`).
    pub fn new(mut rows: Vec<FrontRow>) -> Self {
        rows.sort_by(|a, b| {
            let by_objectives = a.objectives.iter().zip(&b.objectives).map(|(p, q)| p.total_cmp(q));
            let by_point = a.x.iter().zip(&b.x).map(|(p, q)| p.total_cmp(q));
            by_objectives.chain(by_point).find(|o| o.is_ne()).unwrap_or(std::cmp::Ordering::Equal)
        });
        Self { rows }
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// `MAGIC`, `[rows, width, objectives, outputs]` as u32, then each row's point, objectives
    /// and outputs. Every row has the first row's sizes.
    pub fn encode(&self) -> Vec<u8> {
        let first = self.rows.first();
        let width = first.map_or(0, |r| r.x.len());
        let objectives = first.map_or(0, |r| r.objectives.len());
        let outputs = first.map_or(0, |r| r.outputs.len());
        let numbers = self.rows.len() * (width + objectives + outputs);
        let mut bytes = Vec::with_capacity(HEADER_V2 + numbers * 8);
        bytes.extend_from_slice(&MAGIC);
        for n in [self.rows.len(), width, objectives, outputs] {
            bytes.extend_from_slice(&(n as u32).to_le_bytes());
        }
        for row in &self.rows {
            for v in row.x.iter().chain(&row.objectives).chain(&row.outputs) {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
        bytes
    }

    pub fn decode(bytes: &[u8]) -> Result<Self, FrontError> {
        let header = |i: usize| -> Result<usize, FrontError> {
            let chunk = bytes.get(4 * i..4 * i + 4).ok_or(FrontError::TruncatedHeader)?;
            Ok(u32::from_le_bytes(chunk.try_into().expect("4 bytes")) as usize)
        };
        let versioned = bytes.get(..4) == Some(&MAGIC[..]) && bytes.len() >= HEADER_V2;
        let (start, count, width, objectives, outputs) = if versioned {
            (HEADER_V2, header(1)?, header(2)?, header(3)?, header(4)?)
        } else {
            (HEADER_V1, header(0)?, header(1)?, header(2)?, 0)
        };
        let row = width + objectives + outputs;
        // A damaged header must not overflow: it names a length no blob has.
        let expected = row
            .checked_mul(count)
            .and_then(|n| n.checked_mul(8))
            .and_then(|n| n.checked_add(start));
        if expected != Some(bytes.len()) {
            let bytes = bytes.len();
            return Err(FrontError::Length { bytes, count, width, objectives, outputs });
        }
        let numbers: Vec<f64> = bytes[start..]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        let rows = numbers
            .chunks_exact(row.max(1))
            .take(count)
            .map(|c| FrontRow {
                x: c[..width].to_vec(),
                objectives: c[width..width + objectives].to_vec(),
                outputs: c[width + objectives..].to_vec(),
            })
            .collect();
        Ok(Self { rows })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(x: Vec<f64>, objectives: Vec<f64>, outputs: Vec<f64>) -> FrontRow {
        FrontRow { x, objectives, outputs }
    }

    #[test]
    fn encodes_exactly_and_orders_by_first_objective() {
        let front = FrontMatrix::new(vec![
            row(vec![0.1, 0.2], vec![3.0, -1e-300], vec![0.5, -0.0, 90.0]),
            row(vec![f64::MIN_POSITIVE, 1.0 / 3.0], vec![1.0, 2.0], vec![5e-324, 1.0, 2.0]),
        ]);
        assert_eq!(front.rows[0].objectives[0], 1.0);
        let decoded = FrontMatrix::decode(&front.encode()).unwrap();
        assert_eq!(decoded, front);
        assert!(FrontMatrix::decode(&front.encode()[..20]).is_err());
        assert_eq!(FrontMatrix::decode(&FrontMatrix::default().encode()).unwrap().len(), 0);
        assert_eq!(FrontMatrix::decode(&[1, 2]), Err(FrontError::TruncatedHeader));
        // A damaged header whose sizes overflow is an error, not a panic.
        let huge = [u32::MAX.to_le_bytes(); 3].concat();
        assert!(matches!(FrontMatrix::decode(&huge), Err(FrontError::Length { .. })));
        let huge = [MAGIC, u32::MAX.to_le_bytes(), u32::MAX.to_le_bytes(), [0; 4], [0; 4]].concat();
        assert!(matches!(FrontMatrix::decode(&huge), Err(FrontError::Length { .. })));
    }

    /// Fronts stored before outputs were kept: `[rows, width, objectives]`, then the numbers.
    #[test]
    fn decodes_the_first_layout_without_outputs() {
        let mut bytes = Vec::new();
        for n in [2u32, 1, 2] {
            bytes.extend_from_slice(&n.to_le_bytes());
        }
        for v in [0.5, 1.0, 2.0, 0.25, 3.0, -1e-300] {
            bytes.extend_from_slice(&f64::to_le_bytes(v));
        }
        let decoded = FrontMatrix::decode(&bytes).unwrap();
        let expected = vec![
            row(vec![0.5], vec![1.0, 2.0], vec![]),
            row(vec![0.25], vec![3.0, -1e-300], vec![]),
        ];
        assert_eq!(decoded.rows, expected);
        // An empty first-layout front.
        assert!(FrontMatrix::decode(&[0u8; 12]).unwrap().is_empty());
    }
}
