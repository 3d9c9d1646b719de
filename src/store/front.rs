//! A generation's front in storage: the designs' points, objective values and outputs (the
//! design problem's tip) as little-endian f64s (exact, and a tenth of the size of JSON with
//! names); the names come from the job's layout when the front is served.
//!
//! A front is stored whole (a *keyframe*) or as a *delta* against one earlier keyframe of the
//! same job: the designs it shares bit for bit with the keyframe are u32 indices into it, the
//! others are written out. Consecutive fronts of an optimisation share most of their designs, so
//! a delta is a small fraction of the front; reading one needs its keyframe and nothing else.
//!
//! Layouts that decode:
//! - version 3, a delta (`DELTA_MAGIC`, then rows, width, objectives, outputs, the keyframe's
//!   rows and the number of written-out rows as u32; one u32 per row: its index in the keyframe
//!   or `LITERAL`; then the written-out rows' numbers, in order);
//! - version 2, whole (`MAGIC`, then rows, width, objectives, outputs as u32, then the numbers);
//! - the first one, whole, without a version or outputs (rows, width, objectives), whose rows
//!   decode with no outputs.

use std::collections::HashMap;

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
/// `b"BF\x03\0"` (214,594 as a first-layout row count): a delta against a keyframe.
const DELTA_MAGIC: [u8; 4] = *b"BF\x03\0";
const HEADER_V1: usize = 12;
const HEADER_V2: usize = 20;
const HEADER_DELTA: usize = 28;
/// A delta's row index that means "the next written-out row".
const LITERAL: u32 = u32::MAX;

/// A delta is written while at most this share of the front's rows (numerator, denominator) are
/// not in its keyframe; past it the front becomes the next keyframe. Measured on the paper's job
/// (see docs/performance.md): a half keeps the stored fronts smallest of the shares tried.
const MAX_LITERAL_SHARE: (usize, usize) = (1, 2);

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
    #[error("front: a delta whose keyframe is missing")]
    MissingKeyframe,
    #[error("front: a delta that does not fit its keyframe ({0})")]
    Keyframe(String),
}

/// A whole front's blob (first layout or version 2), read in place.
struct Whole<'a> {
    count: usize,
    width: usize,
    objectives: usize,
    outputs: usize,
    /// The rows' numbers, `row_bytes()` per row.
    body: &'a [u8],
}

impl<'a> Whole<'a> {
    fn read(bytes: &'a [u8]) -> Result<Self, FrontError> {
        let versioned = bytes.get(..4) == Some(&MAGIC[..]) && bytes.len() >= HEADER_V2;
        let (start, count, width, objectives, outputs) = if versioned {
            (HEADER_V2, header(bytes, 1)?, header(bytes, 2)?, header(bytes, 3)?, header(bytes, 4)?)
        } else {
            (HEADER_V1, header(bytes, 0)?, header(bytes, 1)?, header(bytes, 2)?, 0)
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
        Ok(Self { count, width, objectives, outputs, body: &bytes[start..] })
    }

    fn row_bytes(&self) -> usize {
        8 * (self.width + self.objectives + self.outputs)
    }

    fn row(&self, i: usize) -> &'a [u8] {
        let size = self.row_bytes();
        &self.body[i * size..(i + 1) * size]
    }

    fn sizes(&self) -> [usize; 3] {
        [self.width, self.objectives, self.outputs]
    }
}

/// The `i`-th u32 of `bytes`.
fn header(bytes: &[u8], i: usize) -> Result<usize, FrontError> {
    let chunk = bytes.get(4 * i..4 * i + 4).ok_or(FrontError::TruncatedHeader)?;
    Ok(u32::from_le_bytes(chunk.try_into().expect("4 bytes")) as usize)
}

fn is_delta(bytes: &[u8]) -> bool {
    bytes.get(..4) == Some(&DELTA_MAGIC[..])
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

    /// The sizes of a row: every row has the first row's.
    fn sizes(&self) -> [usize; 3] {
        let first = self.rows.first();
        [
            first.map_or(0, |r| r.x.len()),
            first.map_or(0, |r| r.objectives.len()),
            first.map_or(0, |r| r.outputs.len()),
        ]
    }

    fn push_row(bytes: &mut Vec<u8>, row: &FrontRow) {
        for v in row.x.iter().chain(&row.objectives).chain(&row.outputs) {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }

    /// The whole front (a keyframe): `MAGIC`, `[rows, width, objectives, outputs]` as u32, then
    /// each row's point, objectives and outputs.
    pub fn encode(&self) -> Vec<u8> {
        let [width, objectives, outputs] = self.sizes();
        let numbers = self.rows.len() * (width + objectives + outputs);
        let mut bytes = Vec::with_capacity(HEADER_V2 + numbers * 8);
        bytes.extend_from_slice(&MAGIC);
        for n in [self.rows.len(), width, objectives, outputs] {
            bytes.extend_from_slice(&(n as u32).to_le_bytes());
        }
        for row in &self.rows {
            Self::push_row(&mut bytes, row);
        }
        bytes
    }

    /// This front as a delta against `keyframe` (a whole front's blob, as [`encode`](Self::encode)
    /// writes it), or `None` when it should be stored whole: `keyframe` is not a whole front of
    /// the same sizes, or too many of this front's rows are not in it (`MAX_LITERAL_SHARE`).
    pub fn encode_delta(&self, keyframe: &[u8]) -> Option<Vec<u8>> {
        let key = Whole::read(keyframe).ok()?;
        if self.rows.is_empty() || key.sizes() != self.sizes() || key.count >= LITERAL as usize {
            return None;
        }
        let mut index: HashMap<&[u8], u32> = HashMap::with_capacity(key.count);
        for i in (0..key.count).rev() {
            // The first of equal rows wins (inserted last).
            index.insert(key.row(i), i as u32);
        }
        let mut refs = Vec::with_capacity(self.rows.len());
        let mut literals = Vec::new();
        let mut row_bytes = Vec::with_capacity(key.row_bytes());
        for row in &self.rows {
            row_bytes.clear();
            Self::push_row(&mut row_bytes, row);
            match index.get(row_bytes.as_slice()) {
                Some(&i) => refs.push(i),
                None => {
                    refs.push(LITERAL);
                    literals.extend_from_slice(&row_bytes);
                }
            }
        }
        let written = refs.iter().filter(|&&r| r == LITERAL).count();
        let (share, of) = MAX_LITERAL_SHARE;
        if written * of > self.rows.len() * share {
            return None;
        }
        let [width, objectives, outputs] = self.sizes();
        let mut bytes = Vec::with_capacity(HEADER_DELTA + 4 * refs.len() + literals.len());
        bytes.extend_from_slice(&DELTA_MAGIC);
        for n in [self.rows.len(), width, objectives, outputs, key.count, written] {
            bytes.extend_from_slice(&(n as u32).to_le_bytes());
        }
        for r in refs {
            bytes.extend_from_slice(&r.to_le_bytes());
        }
        bytes.extend_from_slice(&literals);
        Some(bytes)
    }

    /// Whether `bytes` is a delta, which decodes only with its keyframe.
    pub fn is_delta(bytes: &[u8]) -> bool {
        is_delta(bytes)
    }

    /// A whole front (a delta is [`FrontError::MissingKeyframe`]: see
    /// [`decode_with`](Self::decode_with)).
    pub fn decode(bytes: &[u8]) -> Result<Self, FrontError> {
        Self::decode_with(bytes, None)
    }

    /// A stored front: whole, or a delta against `keyframe` (the blob of the whole front it was
    /// written against; ignored for a whole front).
    pub fn decode_with(bytes: &[u8], keyframe: Option<&[u8]>) -> Result<Self, FrontError> {
        if !is_delta(bytes) {
            let whole = Whole::read(bytes)?;
            let rows = (0..whole.count).map(|i| Self::row_of(whole.row(i), whole.sizes()));
            return Ok(Self { rows: rows.collect() });
        }
        let keyframe = keyframe.ok_or(FrontError::MissingKeyframe)?;
        if is_delta(keyframe) {
            return Err(FrontError::Keyframe("the keyframe is itself a delta".into()));
        }
        let key = Whole::read(keyframe)?;
        let [count, width, objectives, outputs, key_count, written] =
            [1, 2, 3, 4, 5, 6].map(|i| header(bytes, i));
        let (count, width, objectives, outputs) = (count?, width?, objectives?, outputs?);
        let (key_count, written) = (key_count?, written?);
        let row = 8 * (width + objectives + outputs);
        let expected = count
            .checked_mul(4)
            .and_then(|refs| written.checked_mul(row).and_then(|l| l.checked_add(refs)))
            .and_then(|n| n.checked_add(HEADER_DELTA));
        if expected != Some(bytes.len()) || written > count {
            let bytes = bytes.len();
            return Err(FrontError::Length { bytes, count, width, objectives, outputs });
        }
        if key.sizes() != [width, objectives, outputs] || key.count != key_count {
            return Err(FrontError::Keyframe(format!(
                "it has {} rows of {:?} numbers, the delta expects {key_count} of {:?}",
                key.count,
                key.sizes(),
                [width, objectives, outputs]
            )));
        }
        let refs = &bytes[HEADER_DELTA..HEADER_DELTA + 4 * count];
        let mut literals = bytes[HEADER_DELTA + 4 * count..].chunks_exact(row.max(1));
        let mut rows = Vec::with_capacity(count);
        for r in refs.chunks_exact(4) {
            let r = u32::from_le_bytes(r.try_into().expect("4 bytes"));
            let source = if r == LITERAL {
                literals.next().ok_or_else(|| FrontError::Keyframe("too few rows".into()))?
            } else if (r as usize) < key.count {
                key.row(r as usize)
            } else {
                return Err(FrontError::Keyframe(format!("row {r} of {}", key.count)));
            };
            rows.push(Self::row_of(source, key.sizes()));
        }
        if literals.next().is_some() {
            return Err(FrontError::Keyframe("written-out rows left over".into()));
        }
        Ok(Self { rows })
    }

    fn row_of(bytes: &[u8], [width, objectives, _]: [usize; 3]) -> FrontRow {
        let numbers: Vec<f64> = bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        FrontRow {
            x: numbers[..width].to_vec(),
            objectives: numbers[width..width + objectives].to_vec(),
            outputs: numbers[width + objectives..].to_vec(),
        }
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

    /// A front of `n` designs whose numbers come from `seed`, with NaN payloads, -0.0 and
    /// infinities among them.
    fn designs(seeds: std::ops::Range<u32>) -> Vec<FrontRow> {
        seeds
            .map(|s| {
                let s = s as f64;
                row(
                    vec![s / 7.0, -0.0, f64::from_bits(0x7ff8_0000_dead_0000 | s as u64)],
                    vec![s, f64::INFINITY, 1e-300 * s],
                    vec![f64::NEG_INFINITY, 5e-324, s.sqrt()],
                )
            })
            .collect()
    }

    fn bits(front: &FrontMatrix) -> Vec<Vec<u64>> {
        let numbers = |r: &FrontRow| r.x.iter().chain(&r.objectives).chain(&r.outputs).copied();
        front.rows.iter().map(|r| numbers(r).map(f64::to_bits).collect()).collect()
    }

    #[test]
    fn a_delta_round_trips_bit_for_bit_against_its_keyframe() {
        let keyframe = FrontMatrix::new(designs(0..10)).encode();
        // Six designs of the keyframe (one twice), two new ones.
        let mut rows = designs(2..8);
        rows.extend(designs(40..42));
        rows.push(designs(3..4).remove(0));
        let front = FrontMatrix::new(rows);
        let delta = front.encode_delta(&keyframe).expect("2 new rows of 9 fit a delta");
        assert!(FrontMatrix::is_delta(&delta));
        assert!(delta.len() < front.encode().len() / 2, "{} bytes", delta.len());
        let decoded = FrontMatrix::decode_with(&delta, Some(&keyframe)).unwrap();
        assert_eq!(bits(&decoded), bits(&front));
        // A whole front ignores any keyframe given.
        let whole = FrontMatrix::decode_with(&front.encode(), Some(&keyframe)).unwrap();
        assert_eq!(bits(&whole), bits(&front));
    }

    #[test]
    fn a_front_mostly_new_to_the_keyframe_is_stored_whole() {
        let keyframe = FrontMatrix::new(designs(0..10)).encode();
        let mut rows = designs(0..4);
        rows.extend(designs(20..25));
        assert!(FrontMatrix::new(rows).encode_delta(&keyframe).is_none(), "5 of 9 new");
        let mut rows = designs(0..5);
        rows.extend(designs(20..25));
        assert!(FrontMatrix::new(rows).encode_delta(&keyframe).is_some(), "5 of 10 new");
        // Rows of other sizes, an empty front, a keyframe that is no whole front.
        let wider = vec![row(vec![1.0; 4], vec![1.0; 3], vec![1.0; 3])];
        assert!(FrontMatrix::new(wider).encode_delta(&keyframe).is_none());
        assert!(FrontMatrix::default().encode_delta(&keyframe).is_none());
        let front = FrontMatrix::new(designs(0..3));
        assert!(front.encode_delta(&[1, 2, 3]).is_none());
        let delta = front.encode_delta(&keyframe).unwrap();
        assert!(front.encode_delta(&delta).is_none(), "a delta is no keyframe");
    }

    #[test]
    fn a_delta_without_its_keyframe_is_a_typed_error() {
        let keyframe = FrontMatrix::new(designs(0..10)).encode();
        let front = FrontMatrix::new(designs(1..9));
        let delta = front.encode_delta(&keyframe).unwrap();
        assert_eq!(FrontMatrix::decode(&delta), Err(FrontError::MissingKeyframe));
        assert_eq!(FrontMatrix::decode_with(&delta, None), Err(FrontError::MissingKeyframe));
        // Another keyframe than the one it was written against.
        let other = FrontMatrix::new(designs(0..9)).encode();
        let wrong = FrontMatrix::decode_with(&delta, Some(&other));
        assert!(matches!(wrong, Err(FrontError::Keyframe(_))), "{wrong:?}");
        assert!(matches!(
            FrontMatrix::decode_with(&delta, Some(&delta)),
            Err(FrontError::Keyframe(_))
        ));
        // Truncated or damaged deltas: errors, never panics.
        for end in [3, 10, HEADER_DELTA, delta.len() - 1] {
            assert!(FrontMatrix::decode_with(&delta[..end], Some(&keyframe)).is_err(), "{end}");
        }
        let mut out_of_range = delta.clone();
        out_of_range[HEADER_DELTA..HEADER_DELTA + 4].copy_from_slice(&77u32.to_le_bytes());
        let decoded = FrontMatrix::decode_with(&out_of_range, Some(&keyframe));
        assert!(matches!(decoded, Err(FrontError::Keyframe(_))), "{decoded:?}");
        let mut huge = delta;
        huge[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
        huge[24..28].copy_from_slice(&u32::MAX.to_le_bytes());
        let decoded = FrontMatrix::decode_with(&huge, Some(&keyframe));
        assert!(matches!(decoded, Err(FrontError::Length { .. })), "{decoded:?}");
    }

    /// An old job resumed after an upgrade: its last front, in the first layout, is a keyframe.
    #[test]
    fn a_first_layout_front_serves_as_a_keyframe() {
        let mut keyframe = Vec::new();
        for n in [2u32, 1, 2] {
            keyframe.extend_from_slice(&n.to_le_bytes());
        }
        for v in [0.5, 1.0, 2.0, 0.25, 3.0, -1e-300] {
            keyframe.extend_from_slice(&f64::to_le_bytes(v));
        }
        let front = FrontMatrix::new(vec![row(vec![0.25], vec![3.0, -1e-300], vec![])]);
        let delta = front.encode_delta(&keyframe).expect("all rows in the keyframe");
        assert_eq!(FrontMatrix::decode_with(&delta, Some(&keyframe)).unwrap(), front);
    }
}
