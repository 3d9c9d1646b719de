//! A generation's front in storage: the designs' points and objective values as little-endian
//! f64s in one blob (exact, and a tenth of the size of JSON with names); the names come from the
//! job's layout when the front is served.

/// The designs of one front, ordered by the first objective (so `k` is stable).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrontMatrix {
    pub rows: Vec<FrontRow>,
}

/// One design: its flat point and its objective values.
#[derive(Debug, Clone, PartialEq)]
pub struct FrontRow {
    pub x: Vec<f64>,
    pub objectives: Vec<f64>,
}

const HEADER: usize = 12;

/// Why a stored front does not decode.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrontError {
    #[error("front: truncated header")]
    TruncatedHeader,
    #[error("front: {bytes} bytes do not hold {count} rows of {width} + {objectives} numbers")]
    Length { bytes: usize, count: usize, width: usize, objectives: usize },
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

    /// `[rows, width, objectives]` as u32, then each row's point and objectives.
    pub fn encode(&self) -> Vec<u8> {
        let width = self.rows.first().map_or(0, |r| r.x.len());
        let objectives = self.rows.first().map_or(0, |r| r.objectives.len());
        let mut bytes = Vec::with_capacity(HEADER + self.rows.len() * (width + objectives) * 8);
        for n in [self.rows.len(), width, objectives] {
            bytes.extend_from_slice(&(n as u32).to_le_bytes());
        }
        for row in &self.rows {
            for v in row.x.iter().chain(&row.objectives) {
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
        let (count, width, objectives) = (header(0)?, header(1)?, header(2)?);
        // A damaged header must not overflow: it names a length no blob has.
        let expected = (width + objectives)
            .checked_mul(count)
            .and_then(|n| n.checked_mul(8))
            .and_then(|n| n.checked_add(HEADER));
        if expected != Some(bytes.len()) {
            return Err(FrontError::Length { bytes: bytes.len(), count, width, objectives });
        }
        let numbers: Vec<f64> = bytes[HEADER..]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        let rows = numbers
            .chunks_exact((width + objectives).max(1))
            .take(count)
            .map(|c| FrontRow { x: c[..width].to_vec(), objectives: c[width..].to_vec() })
            .collect();
        Ok(Self { rows })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodes_exactly_and_orders_by_first_objective() {
        let front = FrontMatrix::new(vec![
            FrontRow { x: vec![0.1, 0.2], objectives: vec![3.0, -1e-300] },
            FrontRow { x: vec![f64::MIN_POSITIVE, 1.0 / 3.0], objectives: vec![1.0, 2.0] },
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
    }
}
