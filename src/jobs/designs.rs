//! Designs of stored fronts, simulated again on demand for what is not stored (shapes, and the
//! tips of fronts stored before tips were): the job's problem is parsed once and kept, and each
//! design's report (tip, shape, objectives) is kept by its exact point, so a front that changes
//! by a few designs per generation costs a few simulations, not a hundred. Simulations run on rayon's global pool, apart from the workers'
//! pools, so reading a running job does not wait for its generation to end.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use serde_json::Value;
use uuid::Uuid;

use super::{on_rayon, ComputeError};
use crate::design::algorithm::Overrides;
use crate::design::error::Error as DesignError;
use crate::design::run::PreparedRun;
use crate::design::{DesignProblem, DesignReport};

/// Problems kept at once; beyond, the cache starts again (jobs are looked at in bursts).
const MAX_PROBLEMS: usize = 32;
/// Reports kept per problem.
const MAX_REPORTS: usize = 4096;

#[derive(Default)]
pub struct DesignCache {
    problems: Mutex<HashMap<Uuid, Arc<JobDesigns>>>,
    /// Designs simulated so far, by every job's reports: what a read cost.
    simulated: Arc<AtomicU64>,
}

/// One job's problem and the reports of its designs seen so far.
pub struct JobDesigns {
    pub problem: DesignProblem,
    reports: Mutex<HashMap<Vec<u64>, Arc<DesignReport>>>,
    /// Held while simulating missing designs, so that concurrent requests for a new front wait
    /// for one computation instead of each simulating the same designs (which, under load,
    /// queued work faster than the cores could do it).
    computing: tokio::sync::Mutex<()>,
    simulated: Arc<AtomicU64>,
}

/// The points whose reports are not kept yet.
fn missing_points(designs: &JobDesigns, points: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let reports = designs.reports.lock().expect("cache lock");
    points.iter().filter(|x| !reports.contains_key(&key(x))).cloned().collect()
}

fn key(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// Why a stored job's designs could not be reported: the stored document no longer validates,
/// or a stored design no longer simulates. Either is a bug, never the client's fault.
#[derive(Debug, thiserror::Error)]
pub enum DesignsError {
    #[error(transparent)]
    Problem(#[from] DesignError),
    /// Why the design failed to simulate, as the optimiser records a failed evaluation.
    #[error("a stored design no longer simulates: {0}")]
    Report(String),
    #[error(transparent)]
    Compute(#[from] ComputeError),
}

impl DesignCache {
    /// The job's problem, parsed from its run document on first use.
    pub async fn job(
        &self,
        job: Uuid,
        run_document: &Value,
    ) -> Result<Arc<JobDesigns>, DesignsError> {
        if let Some(found) = self.problems.lock().expect("cache lock").get(&job) {
            return Ok(found.clone());
        }
        let document = run_document.clone();
        let problem =
            on_rayon(None, move || PreparedRun::from_json(&document, &Overrides::default()))
                .await??
                .problem;
        let designs = Arc::new(JobDesigns {
            problem,
            reports: Mutex::default(),
            computing: tokio::sync::Mutex::new(()),
            simulated: self.simulated.clone(),
        });
        let mut problems = self.problems.lock().expect("cache lock");
        if problems.len() >= MAX_PROBLEMS {
            problems.clear();
        }
        problems.insert(job, designs.clone());
        Ok(designs)
    }

    /// How many designs the cache has simulated since it was made.
    pub fn simulations(&self) -> u64 {
        self.simulated.load(Ordering::Relaxed)
    }

    /// Forgets a deleted job.
    pub fn forget(&self, job: Uuid) {
        self.problems.lock().expect("cache lock").remove(&job);
    }
}

impl JobDesigns {
    /// Reports of the designs at `points`, simulating only those not seen before (in parallel).
    pub async fn reports(
        self: &Arc<Self>,
        points: Vec<Vec<f64>>,
    ) -> Result<Vec<Arc<DesignReport>>, DesignsError> {
        let _computing;
        let mut missing = missing_points(self, &points);
        if !missing.is_empty() {
            // Whoever held the lock may have simulated these meanwhile.
            _computing = self.computing.lock().await;
            missing = missing_points(self, &points);
        }
        if !missing.is_empty() {
            self.simulated.fetch_add(missing.len() as u64, Ordering::Relaxed);
            let this = self.clone();
            let computed = on_rayon(None, move || {
                use rayon::prelude::*;
                missing
                    .par_iter()
                    .map(|x| match this.problem.report(x) {
                        Ok(report) => Ok((key(x), Arc::new(report))),
                        Err(reason) => Err(DesignsError::Report(reason)),
                    })
                    .collect::<Result<Vec<_>, DesignsError>>()
            })
            .await??;
            let mut reports = self.reports.lock().expect("cache lock");
            if reports.len() + computed.len() > MAX_REPORTS {
                reports.clear();
            }
            reports.extend(computed);
        }
        let reports = self.reports.lock().expect("cache lock");
        let mut found = Vec::with_capacity(points.len());
        for x in &points {
            match reports.get(&key(x)) {
                Some(report) => found.push(report.clone()),
                // Evicted between the two locks: simulate this one directly.
                None => {
                    self.simulated.fetch_add(1, Ordering::Relaxed);
                    found.push(Arc::new(self.problem.report(x).map_err(DesignsError::Report)?));
                }
            }
        }
        Ok(found)
    }
}
