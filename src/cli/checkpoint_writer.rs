//! `optimize --out` writes a checkpoint after every generation. Serialising it and replacing the
//! file is serial work: done in the generation loop, both cores wait for it (about 0.6 ms of
//! system time per generation on the M-shape problem, some 7 % of a two-thread generation). A
//! writer thread does it instead while the next generation is evaluated.
//!
//! At most one checkpoint is in flight: handing one over waits until the writer has finished
//! the one before, so the file on disk is never more than one generation behind the last
//! complete one, and it is always a whole checkpoint (written beside and renamed into place).

use std::path::PathBuf;
use std::sync::mpsc::{sync_channel, SyncSender};
use std::thread::JoinHandle;

use beamopt::optim::Checkpoint;

use super::sweep::write_file;

pub(super) struct CheckpointWriter {
    sender: Option<SyncSender<Checkpoint>>,
    thread: Option<JoinHandle<Result<(), String>>>,
}

impl CheckpointWriter {
    /// A writer thread that writes each checkpoint handed over to `path`.
    pub fn spawn(path: PathBuf) -> Self {
        // A rendezvous channel: `send` returns once the writer has taken the checkpoint, that
        // is, once it has finished writing the previous one.
        let (sender, checkpoints) = sync_channel::<Checkpoint>(0);
        let thread = std::thread::spawn(move || {
            for checkpoint in checkpoints {
                let json = serde_json::to_string(&checkpoint).map_err(|e| e.to_string())?;
                write_file(&path, &json)?;
            }
            Ok(())
        });
        Self { sender: Some(sender), thread: Some(thread) }
    }

    /// Hands `checkpoint` to the writer. An error is that of an earlier write, after which the
    /// writer has stopped.
    pub fn write(&mut self, checkpoint: Checkpoint) -> Result<(), String> {
        let sent = self.sender.as_ref().map(|s| s.send(checkpoint).is_ok());
        match sent {
            Some(true) => Ok(()),
            _ => Err(self.join().err().unwrap_or_else(|| "the checkpoint writer stopped".into())),
        }
    }

    /// Waits until every checkpoint handed over is written.
    pub fn finish(mut self) -> Result<(), String> {
        self.join()
    }

    fn join(&mut self) -> Result<(), String> {
        self.sender = None;
        match self.thread.take() {
            Some(thread) => {
                thread.join().map_err(|_| "the checkpoint writer panicked".to_string())?
            }
            None => Ok(()),
        }
    }
}

impl Drop for CheckpointWriter {
    fn drop(&mut self) {
        // Nothing handed over is lost when the run ends early.
        let _ = self.join();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use beamopt::optim::{Nsga2Config, Run, Zdt1};

    fn checkpoint(generation: usize) -> Checkpoint {
        let problem = Zdt1::new(4).expect("a problem");
        let mut state =
            Run::new(&problem, &Nsga2Config::default()).expect("a run").checkpoint().clone();
        state.generation = generation;
        state
    }

    #[test]
    fn the_file_holds_the_last_checkpoint_once_finished() {
        let dir = std::env::temp_dir().join(format!("beamopt-writer-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("checkpoint.json");
        let mut writer = CheckpointWriter::spawn(path.clone());
        for g in 1..=20 {
            writer.write(checkpoint(g)).unwrap();
        }
        writer.finish().unwrap();
        let written: Checkpoint =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(written.generation, 20);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_write_is_reported_by_the_next_hand_over() {
        let path = std::env::temp_dir().join("beamopt-no-such-dir").join("x").join("c.json");
        let mut writer = CheckpointWriter::spawn(path);
        // The first hand-over is taken; its write fails; a later one reports it.
        let mut outcome = Ok(());
        for g in 1..=3 {
            outcome = writer.write(checkpoint(g));
            if outcome.is_err() {
                break;
            }
        }
        let error = outcome.err().or_else(|| writer.finish().err()).expect("an error");
        assert!(error.contains("c.json"), "{error}");
    }
}
