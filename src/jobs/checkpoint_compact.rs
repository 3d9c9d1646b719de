//! The optimiser's checkpoint as the service stores it after every generation: the population
//! as little-endian f64s (exact, bit for bit), everything else as the JSON the command line
//! writes. The population is nearly all of a checkpoint (53 of 56 KB on the paper's job), and
//! as JSON its numbers took most of each generation's write: at population 10,000, 60 ms to
//! encode and a 5.5 MB row to rewrite and commit.
//!
//! Layout: `MAGIC`; the header's length as u32 and the header (the checkpoint's JSON with an
//! empty population); the population's size as u32; then per individual the lengths of `x`,
//! `objectives`, `constraints` and `outputs` as u32 and their numbers, `violation`, `rank` as
//! u64, `crowding`, and the failure's UTF-8 length as u32 (`NO_FAILURE` for none) and text.
//! Every integer and number is little-endian.

use crate::design::run::{parse_checkpoint, CheckpointError};
use crate::optim::{Checkpoint, Individual};

/// `b"BC\x01\0"`: never the first byte of JSON text, so the two forms cannot be confused.
const MAGIC: [u8; 4] = *b"BC\x01\0";
const NO_FAILURE: u32 = u32::MAX;

/// Why stored bytes are not a compact checkpoint.
#[derive(Debug, thiserror::Error)]
pub enum CompactCheckpointError {
    #[error("checkpoint: not a compact checkpoint (its first bytes are not {MAGIC:?})")]
    Magic,
    #[error("checkpoint: truncated at byte {0}")]
    Truncated(usize),
    #[error("checkpoint: {0} bytes after the population")]
    Trailing(usize),
    #[error("checkpoint: a failure's text is not UTF-8")]
    FailureText,
    #[error("checkpoint: {0}")]
    HeaderJson(#[source] serde_json::Error),
    #[error(transparent)]
    Header(#[from] CheckpointError),
}

/// The compact form of `state`, which it takes apart: the header is the checkpoint's own JSON
/// with the population taken out, so it holds exactly what the JSON form does.
pub fn encode(mut state: Checkpoint) -> Result<Vec<u8>, serde_json::Error> {
    let population = std::mem::take(&mut state.population);
    let header = serde_json::to_vec(&state)?;
    let numbers: usize = population
        .iter()
        .map(|i| i.x.len() + i.objectives.len() + i.constraints.len() + i.outputs.len() + 3)
        .sum();
    let mut bytes = Vec::with_capacity(12 + header.len() + numbers * 8 + population.len() * 20);
    bytes.extend_from_slice(&MAGIC);
    put_len(&mut bytes, header.len());
    bytes.extend_from_slice(&header);
    put_len(&mut bytes, population.len());
    for individual in &population {
        let Individual { x, objectives, constraints, outputs, violation, failure, rank, crowding } =
            individual;
        for numbers in [x, objectives, constraints, outputs] {
            put_len(&mut bytes, numbers.len());
        }
        for number in [x, objectives, constraints, outputs].into_iter().flatten() {
            bytes.extend_from_slice(&number.to_le_bytes());
        }
        bytes.extend_from_slice(&violation.to_le_bytes());
        bytes.extend_from_slice(&(*rank as u64).to_le_bytes());
        bytes.extend_from_slice(&crowding.to_le_bytes());
        match failure {
            None => bytes.extend_from_slice(&NO_FAILURE.to_le_bytes()),
            Some(reason) => {
                put_len(&mut bytes, reason.len());
                bytes.extend_from_slice(reason.as_bytes());
            }
        }
    }
    Ok(bytes)
}

/// The checkpoint `bytes` hold; its header is checked as a JSON checkpoint is (layout version).
pub fn decode(bytes: &[u8]) -> Result<Checkpoint, CompactCheckpointError> {
    let mut reader = Reader { bytes, at: 0 };
    if reader.take(MAGIC.len())? != MAGIC {
        return Err(CompactCheckpointError::Magic);
    }
    let header_len = reader.len()?;
    let header = serde_json::from_slice(reader.take(header_len)?)
        .map_err(CompactCheckpointError::HeaderJson)?;
    let mut state = parse_checkpoint(header)?;
    let count = reader.len()?;
    // Each individual takes at least 44 bytes: a count beyond what is left is corrupt, not a
    // reason to reserve memory for it.
    state.population = Vec::with_capacity(count.min(bytes.len() / 44));
    for _ in 0..count {
        let lengths = [reader.len()?, reader.len()?, reader.len()?, reader.len()?];
        let [x, objectives, constraints, outputs] = lengths.map(|n| reader.numbers(n));
        let violation = reader.f64()?;
        let rank = reader.u64()? as usize;
        let crowding = reader.f64()?;
        let failure = match reader.u32()? {
            NO_FAILURE => None,
            n => Some(
                String::from_utf8(reader.take(n as usize)?.to_vec())
                    .map_err(|_| CompactCheckpointError::FailureText)?,
            ),
        };
        state.population.push(Individual {
            x: x?,
            objectives: objectives?,
            constraints: constraints?,
            outputs: outputs?,
            violation,
            failure,
            rank,
            crowding,
        });
    }
    match bytes.len() - reader.at {
        0 => Ok(state),
        left => Err(CompactCheckpointError::Trailing(left)),
    }
}

/// A stored checkpoint: the compact form, or the JSON text earlier versions stored.
pub fn decode_stored(bytes: &[u8]) -> Result<Checkpoint, CompactCheckpointError> {
    if bytes.starts_with(&MAGIC) {
        decode(bytes)
    } else {
        let value = serde_json::from_slice(bytes).map_err(CompactCheckpointError::HeaderJson)?;
        Ok(parse_checkpoint(value)?)
    }
}

fn put_len(bytes: &mut Vec<u8>, len: usize) {
    // Lengths are bounded by the service's limits (population, variables) far below u32::MAX.
    bytes.extend_from_slice(&(len as u32).to_le_bytes());
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], CompactCheckpointError> {
        let end = self.at.checked_add(n).filter(|&end| end <= self.bytes.len());
        let end = end.ok_or(CompactCheckpointError::Truncated(self.bytes.len()))?;
        let taken = &self.bytes[self.at..end];
        self.at = end;
        Ok(taken)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], CompactCheckpointError> {
        Ok(self.take(N)?.try_into().expect("N bytes taken"))
    }

    fn u32(&mut self) -> Result<u32, CompactCheckpointError> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    fn len(&mut self) -> Result<usize, CompactCheckpointError> {
        Ok(self.u32()? as usize)
    }

    fn u64(&mut self) -> Result<u64, CompactCheckpointError> {
        Ok(u64::from_le_bytes(self.array()?))
    }

    fn f64(&mut self) -> Result<f64, CompactCheckpointError> {
        Ok(f64::from_le_bytes(self.array()?))
    }

    fn numbers(&mut self, n: usize) -> Result<Vec<f64>, CompactCheckpointError> {
        let raw = self.take(n.checked_mul(8).ok_or(CompactCheckpointError::Truncated(self.at))?)?;
        Ok(raw
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::{optimize, resume, Control, Nsga2Config, RunResult, Termination, Zdt1};

    fn bits(result: &RunResult) -> Vec<u64> {
        let numbers = result.front.iter().flat_map(|i| i.x.iter().chain(&i.objectives));
        numbers.map(|v| v.to_bits()).collect()
    }

    fn run_config(generations: usize) -> Nsga2Config {
        Nsga2Config {
            population: 12,
            termination: Termination { generations: Some(generations), ..Termination::default() },
            ..Nsga2Config::default()
        }
    }

    /// A ZDT1 run's state after generation 3.
    fn state_at_3() -> Checkpoint {
        let mut state = None;
        optimize(&Zdt1::new(6).unwrap(), &run_config(3), |g| {
            state = Some(g.checkpoint());
            Control::Continue
        })
        .unwrap();
        state.expect("a generation was observed")
    }

    /// The compact form, the JSON text written straight from the struct, and the text stored
    /// before that (through a `Value`, its keys sorted) all resume into the run that was never
    /// stopped, bit for bit.
    #[test]
    fn compact_and_older_json_checkpoints_resume_the_same_run() {
        let problem = Zdt1::new(6).unwrap();
        let whole = optimize(&problem, &run_config(6), |_| Control::Continue).unwrap();
        let state = state_at_3();
        let compact = encode(state.clone()).unwrap();
        let json = serde_json::to_vec(&state).unwrap();
        let older = serde_json::to_value(&state).unwrap().to_string().into_bytes();
        assert_ne!(json, older, "the older text orders its keys otherwise");
        assert!(compact.len() < json.len(), "{} against {} bytes", compact.len(), json.len());
        for stored in [compact, json, older] {
            let parsed = decode_stored(&stored).unwrap();
            let termination = run_config(6).termination;
            let resumed = resume(&problem, parsed, termination, |_| Control::Continue).unwrap();
            assert_eq!(bits(&resumed), bits(&whole));
        }
    }

    /// Every field comes back bit for bit, the awkward ones included: a failed individual's
    /// text and missing outputs, numbers JSON cannot hold.
    #[test]
    fn every_field_round_trips_bit_for_bit() {
        let mut state = state_at_3();
        state.population[0].failure = Some("Newton diverged: ‖r‖ = ∞".into());
        state.population[0].outputs.clear();
        state.population[1].crowding = f64::INFINITY;
        state.population[1].violation = -0.0;
        state.population[2].objectives[0] = f64::from_bits(0x7ff8_0000_dead_beef);
        state.population[3].rank = usize::MAX >> 1;
        let decoded = decode(&encode(state.clone()).unwrap()).unwrap();
        let fields = |c: &Checkpoint| -> Vec<String> {
            c.population
                .iter()
                .map(|i| {
                    let numbers = [&i.x, &i.objectives, &i.constraints, &i.outputs];
                    let bits: Vec<Vec<u64>> =
                        numbers.iter().map(|v| v.iter().map(|n| n.to_bits()).collect()).collect();
                    format!(
                        "{bits:?} {} {} {} {:?}",
                        i.violation.to_bits(),
                        i.rank,
                        i.crowding.to_bits(),
                        i.failure
                    )
                })
                .collect()
        };
        assert_eq!(fields(&decoded), fields(&state));
        let header = |c: &Checkpoint| {
            let mut c = c.clone();
            c.population.clear();
            serde_json::to_string(&c).unwrap()
        };
        assert_eq!(header(&decoded), header(&state));
    }

    /// Cut short anywhere, or with bytes after it, a compact checkpoint is an error, not a panic
    /// or a shorter population.
    #[test]
    fn damaged_bytes_are_refused() {
        let bytes = encode(state_at_3()).unwrap();
        for end in 0..bytes.len() {
            assert!(decode(&bytes[..end]).is_err(), "cut at {end} of {}", bytes.len());
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(matches!(decode(&longer), Err(CompactCheckpointError::Trailing(1))));
        let mut huge_count = bytes.clone();
        let at = 8 + u32::from_le_bytes(bytes[4..8].try_into().unwrap()) as usize;
        huge_count[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(decode(&huge_count), Err(CompactCheckpointError::Truncated(_))));
        assert!(matches!(decode(b"{\"version\":2}"), Err(CompactCheckpointError::Magic)));
        let mut other_version = serde_json::to_value(state_at_3()).unwrap();
        other_version["version"] = 99.into();
        let refused = decode_stored(other_version.to_string().as_bytes()).unwrap_err();
        assert!(refused.to_string().contains("version 99"), "{refused}");
    }
}
