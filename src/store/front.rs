//! A generation's front in storage: the designs' points, objective values and outputs (the
//! design problem's tip) as little-endian f64s (exact, and a tenth of the size of JSON with
//! names); the names come from the job's layout when the front is served.
//!
//! A front is stored whole (a *keyframe*) or as a *delta* against the front of the job's
//! generation before it: the designs it shares with that front bit for bit are u32 indices into
//! it, the others are written out. An optimiser's consecutive fronts share most of their designs
//! (about 70 % on the paper's job), so a delta is a fraction of the front. A front decodes from
//! its chain: the keyframe and every delta after it up to the front, read in one statement; a new
//! keyframe starts when the chain's deltas would outweigh `CHAIN_WEIGHT` keyframes, so reading
//! one front reads at most `CHAIN_WEIGHT + 1` whole fronts' worth.
//!
//! Layouts that decode:
//! - version 3, a delta (`DELTA_MAGIC`; rows, width, objectives, outputs, the previous front's
//!   rows and the number of written-out rows as u32; the previous generation as u64; one u32
//!   per row: its index in the previous front or `LITERAL`; then the written-out rows' numbers,
//!   in order);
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
/// `b"BF\x03\0"` (214,594 as a first-layout row count): a delta.
const DELTA_MAGIC: [u8; 4] = *b"BF\x03\0";
const HEADER_V1: usize = 12;
const HEADER_V2: usize = 20;
const HEADER_DELTA: usize = 36;
/// A delta's row index that means "the next written-out row".
const LITERAL: u32 = u32::MAX;

/// A chain's deltas weigh at most this many times its keyframe. Measured on the paper's job (see
/// docs/performance.md): 1 stores its fronts in 1.42 MB, 4 in 1.06 MB, 8 in 0.99 MB, against
/// 2.86 MB whole; 4 keeps a read within five whole fronts.
pub const CHAIN_WEIGHT: usize = 4;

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
    #[error("front of generation {generation}: a delta whose keyframe is missing")]
    MissingKeyframe { generation: u64 },
    #[error("front of generation {generation}: a delta that does not fit the front before it ({detail})")]
    Chain { generation: u64, detail: String },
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

/// A delta's header.
struct Delta<'a> {
    count: usize,
    sizes: [usize; 3],
    previous_count: usize,
    previous_generation: u64,
    refs: &'a [u8],
    literals: &'a [u8],
}

impl<'a> Delta<'a> {
    fn read(bytes: &'a [u8]) -> Result<Self, FrontError> {
        let [count, width, objectives, outputs, previous_count, written] =
            [1, 2, 3, 4, 5, 6].map(|i| header(bytes, i));
        let (count, width, objectives, outputs) = (count?, width?, objectives?, outputs?);
        let (previous_count, written) = (previous_count?, written?);
        let previous = bytes.get(28..HEADER_DELTA).ok_or(FrontError::TruncatedHeader)?;
        let previous_generation = u64::from_le_bytes(previous.try_into().expect("8 bytes"));
        let row = width
            .checked_add(objectives)
            .and_then(|n| n.checked_add(outputs))
            .and_then(|n| n.checked_mul(8));
        // A damaged header must not overflow: it names a length no blob has.
        let expected = count
            .checked_mul(4)
            .and_then(|refs| row?.checked_mul(written)?.checked_add(refs))
            .and_then(|n| n.checked_add(HEADER_DELTA));
        if expected != Some(bytes.len()) || written > count {
            let bytes = bytes.len();
            return Err(FrontError::Length { bytes, count, width, objectives, outputs });
        }
        let (refs, literals) = bytes[HEADER_DELTA..].split_at(4 * count);
        Ok(Self {
            count,
            sizes: [width, objectives, outputs],
            previous_count,
            previous_generation,
            refs,
            literals,
        })
    }
}

fn is_delta(bytes: &[u8]) -> bool {
    bytes.get(..4) == Some(&DELTA_MAGIC[..])
}

fn row_of(bytes: &[u8], [width, objectives, _]: [usize; 3]) -> FrontRow {
    let numbers: Vec<f64> =
        bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
    FrontRow {
        x: numbers[..width].to_vec(),
        objectives: numbers[width..width + objectives].to_vec(),
        outputs: numbers[width + objectives..].to_vec(),
    }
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

    /// This front as a delta against `previous` (the front of generation `previous_generation`),
    /// or `None` when the rows' sizes differ or the delta would be no smaller than the whole.
    pub fn encode_delta(
        &self,
        previous: &FrontMatrix,
        previous_generation: u64,
    ) -> Option<Vec<u8>> {
        let sizes = self.sizes();
        if self.rows.is_empty() || previous.sizes() != sizes || previous.len() >= LITERAL as usize {
            return None;
        }
        let row_size = 8 * sizes.iter().sum::<usize>();
        let mut row_bytes = Vec::with_capacity(row_size);
        let mut index: HashMap<Vec<u8>, u32> = HashMap::with_capacity(previous.len());
        for (i, row) in previous.rows.iter().enumerate().rev() {
            row_bytes.clear();
            Self::push_row(&mut row_bytes, row);
            // The first of equal rows wins (inserted last).
            index.insert(row_bytes.clone(), i as u32);
        }
        let mut refs = Vec::with_capacity(self.rows.len());
        let mut literals = Vec::new();
        for row in &self.rows {
            row_bytes.clear();
            Self::push_row(&mut row_bytes, row);
            match index.get(&row_bytes) {
                Some(&i) => refs.push(i),
                None => {
                    refs.push(LITERAL);
                    literals.extend_from_slice(&row_bytes);
                }
            }
        }
        let written = refs.iter().filter(|&&r| r == LITERAL).count();
        let size = HEADER_DELTA + 4 * refs.len() + literals.len();
        if size >= HEADER_V2 + self.rows.len() * row_size {
            return None;
        }
        let mut bytes = Vec::with_capacity(size);
        bytes.extend_from_slice(&DELTA_MAGIC);
        for n in [self.rows.len(), sizes[0], sizes[1], sizes[2], previous.len(), written] {
            bytes.extend_from_slice(&(n as u32).to_le_bytes());
        }
        bytes.extend_from_slice(&previous_generation.to_le_bytes());
        for r in refs {
            bytes.extend_from_slice(&r.to_le_bytes());
        }
        bytes.extend_from_slice(&literals);
        Some(bytes)
    }

    /// Whether `bytes` is a delta, which decodes only after the front before it
    /// ([`decode_after`](Self::decode_after)).
    pub fn is_delta(bytes: &[u8]) -> bool {
        is_delta(bytes)
    }

    /// A whole front; a delta is [`FrontError::MissingKeyframe`] (see
    /// [`decode_after`](Self::decode_after)).
    pub fn decode(bytes: &[u8]) -> Result<Self, FrontError> {
        if is_delta(bytes) {
            return Err(FrontError::MissingKeyframe { generation: 0 });
        }
        Self::decode_whole(bytes)
    }

    fn decode_whole(bytes: &[u8]) -> Result<Self, FrontError> {
        let whole = Whole::read(bytes)?;
        let rows = (0..whole.count).map(|i| row_of(whole.row(i), whole.sizes()));
        Ok(Self { rows: rows.collect() })
    }

    /// The front of `generation`, stored as `bytes`: whole, or a delta against `previous`, the
    /// front stored before it (`None` at the start of a chain) with its generation.
    pub fn decode_after(
        bytes: &[u8],
        generation: u64,
        previous: Option<(u64, &FrontMatrix)>,
    ) -> Result<Self, FrontError> {
        if !is_delta(bytes) {
            return Self::decode_whole(bytes);
        }
        let delta = Delta::read(bytes)?;
        let Some((previous_generation, previous)) = previous else {
            return Err(FrontError::MissingKeyframe { generation });
        };
        let chain = |detail: String| FrontError::Chain { generation, detail };
        if previous_generation != delta.previous_generation
            || previous.len() != delta.previous_count
            || previous.sizes() != delta.sizes
        {
            return Err(chain(format!(
                "written after generation {} ({} rows of {:?} numbers), read after {} ({} rows \
                 of {:?})",
                delta.previous_generation,
                delta.previous_count,
                delta.sizes,
                previous_generation,
                previous.len(),
                previous.sizes()
            )));
        }
        let row_bytes = 8 * delta.sizes.iter().sum::<usize>();
        let mut literals = delta.literals.chunks_exact(row_bytes.max(1));
        let mut rows = Vec::with_capacity(delta.count);
        for r in delta.refs.chunks_exact(4) {
            let r = u32::from_le_bytes(r.try_into().expect("4 bytes"));
            let row = if r == LITERAL {
                let literal = literals.next().ok_or_else(|| chain("too few rows".into()))?;
                row_of(literal, delta.sizes)
            } else {
                let row = previous.rows.get(r as usize);
                row.ok_or_else(|| chain(format!("row {r} of {}", previous.len())))?.clone()
            };
            rows.push(row);
        }
        if literals.next().is_some() {
            return Err(chain("written-out rows left over".into()));
        }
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

    /// Two designs of one variable and two objectives in the first layout: `[rows, width,
    /// objectives]`, then the numbers.
    fn first_layout_blob() -> Vec<u8> {
        let sizes = [2u32, 1, 2].into_iter().flat_map(u32::to_le_bytes);
        let numbers = [0.5, 1.0, 2.0, 0.25, 3.0, -1e-300].into_iter().flat_map(f64::to_le_bytes);
        sizes.chain(numbers).collect()
    }

    /// Fronts stored before outputs were kept: `[rows, width, objectives]`, then the numbers.
    #[test]
    fn decodes_the_first_layout_without_outputs() {
        let bytes = first_layout_blob();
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
        let numbers = |r: &FrontRow| -> Vec<u64> {
            r.x.iter().chain(&r.objectives).chain(&r.outputs).map(|v| v.to_bits()).collect()
        };
        front.rows.iter().map(numbers).collect()
    }

    #[test]
    fn a_delta_round_trips_bit_for_bit_after_the_front_before_it() {
        let previous = FrontMatrix::new(designs(0..10));
        // Six designs of the previous front (one twice), two new ones.
        let mut rows = designs(2..8);
        rows.extend(designs(40..42));
        rows.push(designs(3..4).remove(0));
        let front = FrontMatrix::new(rows);
        let delta = front.encode_delta(&previous, 4).expect("2 new rows of 9 make a delta");
        assert!(FrontMatrix::is_delta(&delta));
        assert!(delta.len() < front.encode().len() / 2, "{} bytes", delta.len());
        let decoded = FrontMatrix::decode_after(&delta, 5, Some((4, &previous))).unwrap();
        assert_eq!(bits(&decoded), bits(&front));
        // A whole front ignores the front before it.
        let whole = FrontMatrix::decode_after(&front.encode(), 5, Some((4, &previous))).unwrap();
        assert_eq!(bits(&whole), bits(&front));
    }

    #[test]
    fn a_front_whose_delta_is_no_smaller_is_stored_whole() {
        let previous = FrontMatrix::new(designs(0..10));
        let new = FrontMatrix::new(designs(20..30));
        assert!(new.encode_delta(&previous, 1).is_none(), "no design in common");
        let mut rows = designs(0..1);
        rows.extend(designs(20..29));
        assert!(FrontMatrix::new(rows).encode_delta(&previous, 1).is_some(), "one in common");
        // Rows of other sizes, an empty front, an empty previous front.
        let wider = vec![row(vec![1.0; 4], vec![1.0; 3], vec![1.0; 3])];
        assert!(FrontMatrix::new(wider).encode_delta(&previous, 1).is_none());
        assert!(FrontMatrix::default().encode_delta(&previous, 1).is_none());
        assert!(previous.encode_delta(&FrontMatrix::default(), 1).is_none());
    }

    #[test]
    fn a_delta_without_the_front_it_was_written_after_is_a_typed_error() {
        let previous = FrontMatrix::new(designs(0..10));
        let delta = FrontMatrix::new(designs(1..9)).encode_delta(&previous, 7).unwrap();
        assert_eq!(FrontMatrix::decode(&delta), Err(FrontError::MissingKeyframe { generation: 0 }));
        assert_eq!(
            FrontMatrix::decode_after(&delta, 8, None),
            Err(FrontError::MissingKeyframe { generation: 8 })
        );
        // After another generation, or another front.
        let wrong = FrontMatrix::decode_after(&delta, 8, Some((6, &previous)));
        assert!(matches!(wrong, Err(FrontError::Chain { generation: 8, .. })), "{wrong:?}");
        let other = FrontMatrix::new(designs(0..9));
        let wrong = FrontMatrix::decode_after(&delta, 8, Some((7, &other)));
        assert!(matches!(wrong, Err(FrontError::Chain { .. })), "{wrong:?}");
        // Truncated or damaged deltas: errors, never panics.
        let after = Some((7, &previous));
        for end in [3, 10, HEADER_DELTA - 1, HEADER_DELTA, delta.len() - 1] {
            assert!(FrontMatrix::decode_after(&delta[..end], 8, after).is_err(), "{end}");
        }
        let mut out_of_range = delta.clone();
        out_of_range[HEADER_DELTA..HEADER_DELTA + 4].copy_from_slice(&77u32.to_le_bytes());
        let decoded = FrontMatrix::decode_after(&out_of_range, 8, after);
        assert!(matches!(decoded, Err(FrontError::Chain { .. })), "{decoded:?}");
        let mut huge = delta;
        huge[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
        huge[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
        huge[24..28].copy_from_slice(&u32::MAX.to_le_bytes());
        let decoded = FrontMatrix::decode_after(&huge, 8, after);
        assert!(matches!(decoded, Err(FrontError::Length { .. })), "{decoded:?}");
    }

    /// An old job resumed after an upgrade: its last front, in the first layout, starts a chain.
    #[test]
    fn a_first_layout_front_starts_a_chain() {
        let bytes = first_layout_blob();
        let previous = FrontMatrix::decode(&bytes).unwrap();
        let front = FrontMatrix::new(vec![
            row(vec![0.5], vec![1.0, 2.0], vec![]),
            row(vec![0.25], vec![3.0, -1e-300], vec![]),
            row(vec![0.75], vec![4.0, 1.0], vec![]),
        ]);
        let delta = front.encode_delta(&previous, 3).expect("two rows in common");
        assert_eq!(FrontMatrix::decode_after(&delta, 4, Some((3, &previous))).unwrap(), front);
    }
}
