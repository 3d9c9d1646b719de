-- Jobs, their stored generations and their attempts: the same tables and meaning as
-- migrations/sqlite/0001_jobs.sql, in PostgreSQL's own types. Times come from the database's
-- clock (now()), so workers on machines whose clocks disagree still agree on leases.
--
-- Documents, results and checkpoints are `json`, not `jsonb`: `json` keeps the text as written,
-- while `jsonb` turns -0.0 into 0 and stores numbers as decimals, and a checkpoint must give the
-- optimiser back exactly the floats it saved (a job's result depends only on its document).
CREATE TABLE jobs (
    seq                 BIGSERIAL PRIMARY KEY,              -- creation order; the list cursor
    id                  uuid NOT NULL UNIQUE,
    tenant              text NOT NULL,
    kind                text NOT NULL CHECK (kind IN ('optimization', 'sweep', 'accuracy')),
    status              text NOT NULL
                        CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    label               text,
    document            json NOT NULL,                      -- as submitted
    run_document        json NOT NULL,                      -- what the worker runs
    layout              jsonb NOT NULL,                     -- variables and objectives
    created_at          timestamptz NOT NULL DEFAULT now(),
    started_at          timestamptz,
    finished_at         timestamptz,
    attempts            integer NOT NULL DEFAULT 0,         -- claims so far; fences writes
    failed_attempts     integer NOT NULL DEFAULT 0,
    max_attempts        integer NOT NULL,
    progress            jsonb NOT NULL,
    error               text,
    result              json,                               -- once finished
    cancel_requested    boolean NOT NULL DEFAULT false,
    lease_owner         text,
    lease_expires_at    timestamptz,
    checkpoint          json,                               -- optimiser state after the last stored generation
    idempotency_key     text,
    body_hash           text,
    UNIQUE (tenant, idempotency_key)
);
CREATE INDEX jobs_by_tenant ON jobs (tenant, seq);
-- What claim scans: queued jobs and running ones (whose lease may have expired), oldest first.
CREATE INDEX jobs_claimable ON jobs (seq) WHERE status IN ('queued', 'running');

CREATE TABLE generations (
    job_id          uuid NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    generation      bigint NOT NULL,
    evaluations     bigint NOT NULL,
    hypervolume     double precision NOT NULL,
    front_size      bigint NOT NULL,
    elapsed_seconds double precision NOT NULL,
    front           bytea NOT NULL,                         -- see src/store/front.rs
    PRIMARY KEY (job_id, generation)
);

CREATE TABLE attempts (
    job_id      uuid NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    attempt     integer NOT NULL,
    worker      text NOT NULL,
    started_at  timestamptz NOT NULL,
    ended_at    timestamptz,
    outcome     text,
    PRIMARY KEY (job_id, attempt)
);
