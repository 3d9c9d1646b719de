//! Tenancy in the types: a client reaches jobs only through [`TenantStore`], the handle of one
//! tenant (`store.tenant(&tenant)`), whose every read and write is of that tenant's jobs. The
//! tenant-taking methods behind it ([`Scoped`]) live in this private module, so code outside
//! the store cannot call them with some other tenant.

use async_trait::async_trait;
use serde_json::Value;
use uuid::Uuid;

use super::{
    Change, Created, GenerationRecord, GenerationSummary, Job, JobQuery, NewJob, StoreResult,
    StoredRun,
};

/// What a backend answers for one tenant; reached only through [`TenantStore`].
#[async_trait]
pub trait Scoped: Send + Sync {
    async fn create_job(&self, tenant: &str, job: NewJob) -> StoreResult<Created>;
    async fn job(&self, tenant: &str, id: Uuid) -> StoreResult<Option<Job>>;
    async fn list_jobs(
        &self,
        tenant: &str,
        query: &JobQuery,
    ) -> StoreResult<(Vec<Job>, Option<i64>)>;
    async fn document(&self, tenant: &str, id: Uuid) -> StoreResult<Option<Value>>;
    async fn run_document(&self, tenant: &str, id: Uuid) -> StoreResult<Option<StoredRun>>;
    async fn result(&self, tenant: &str, id: Uuid) -> StoreResult<Option<Value>>;
    async fn request_cancel(&self, tenant: &str, id: Uuid) -> StoreResult<Change>;
    async fn delete_job(&self, tenant: &str, id: Uuid) -> StoreResult<Change>;
    async fn generations(
        &self,
        tenant: &str,
        id: Uuid,
        after: u64,
    ) -> StoreResult<Vec<GenerationSummary>>;
    async fn front(
        &self,
        tenant: &str,
        id: Uuid,
        generation: Option<u64>,
    ) -> StoreResult<Option<GenerationRecord>>;
    async fn generations_after(
        &self,
        tenant: &str,
        id: Uuid,
        after: u64,
        limit: usize,
    ) -> StoreResult<Vec<GenerationRecord>>;
}

/// The jobs of one tenant: another tenant's job is not found, whatever its id.
#[derive(Clone, Copy)]
pub struct TenantStore<'a> {
    scoped: &'a dyn Scoped,
    tenant: &'a str,
}

impl<'a> TenantStore<'a> {
    pub(super) fn new(scoped: &'a dyn Scoped, tenant: &'a str) -> Self {
        Self { scoped, tenant }
    }

    pub fn tenant(&self) -> &str {
        self.tenant
    }

    /// Creates the job, unless the tenant's queue is full or the idempotency key was used.
    pub async fn create_job(&self, job: NewJob) -> StoreResult<Created> {
        self.scoped.create_job(self.tenant, job).await
    }

    pub async fn job(&self, id: Uuid) -> StoreResult<Option<Job>> {
        self.scoped.job(self.tenant, id).await
    }

    /// A page of jobs, newest first, and the cursor of the next page.
    pub async fn list_jobs(&self, query: &JobQuery) -> StoreResult<(Vec<Job>, Option<i64>)> {
        self.scoped.list_jobs(self.tenant, query).await
    }

    /// The document as submitted.
    pub async fn document(&self, id: Uuid) -> StoreResult<Option<Value>> {
        self.scoped.document(self.tenant, id).await
    }

    /// The document the worker runs and the layout of its fronts.
    pub async fn run_document(&self, id: Uuid) -> StoreResult<Option<StoredRun>> {
        self.scoped.run_document(self.tenant, id).await
    }

    pub async fn result(&self, id: Uuid) -> StoreResult<Option<Value>> {
        self.scoped.result(self.tenant, id).await
    }

    pub async fn request_cancel(&self, id: Uuid) -> StoreResult<Change> {
        self.scoped.request_cancel(self.tenant, id).await
    }

    pub async fn delete_job(&self, id: Uuid) -> StoreResult<Change> {
        self.scoped.delete_job(self.tenant, id).await
    }

    /// The hypervolume history, oldest first; `None` if the tenant has no such job.
    pub async fn generations(&self, id: Uuid) -> StoreResult<Option<Vec<GenerationSummary>>> {
        let found = self.scoped.generations(self.tenant, id, 0).await?;
        // No generations: a job without any yet, or no job of this tenant.
        if found.is_empty() && self.job(id).await?.is_none() {
            return Ok(None);
        }
        Ok(Some(found))
    }

    /// The summaries of the generations after `after`, oldest first: what a stream that sent
    /// generation `after` has not sent yet, read without the rows it has.
    pub async fn summaries_after(
        &self,
        id: Uuid,
        after: u64,
    ) -> StoreResult<Vec<GenerationSummary>> {
        self.scoped.generations(self.tenant, id, after).await
    }

    /// Generation `generation`, or the latest stored one.
    pub async fn front(
        &self,
        id: Uuid,
        generation: Option<u64>,
    ) -> StoreResult<Option<GenerationRecord>> {
        self.scoped.front(self.tenant, id, generation).await
    }

    /// Stored generations after `after`, oldest first, at most `limit`.
    pub async fn generations_after(
        &self,
        id: Uuid,
        after: u64,
        limit: usize,
    ) -> StoreResult<Vec<GenerationRecord>> {
        self.scoped.generations_after(self.tenant, id, after, limit).await
    }
}
