-- Jobs, their stored generations and their attempts. Times are Unix milliseconds (UTC).
CREATE TABLE jobs (
    seq                 INTEGER PRIMARY KEY AUTOINCREMENT,  -- creation order; the list cursor
    id                  TEXT NOT NULL UNIQUE,
    tenant              TEXT NOT NULL,
    kind                TEXT NOT NULL,
    status              TEXT NOT NULL,
    label               TEXT,
    document            TEXT NOT NULL,                      -- as submitted (JSON)
    run_document        TEXT NOT NULL,                      -- what the worker runs (JSON)
    layout              TEXT NOT NULL,                      -- variables and objectives (JSON)
    created_at          INTEGER NOT NULL,
    started_at          INTEGER,
    finished_at         INTEGER,
    attempts            INTEGER NOT NULL DEFAULT 0,         -- claims so far; fences writes
    failed_attempts     INTEGER NOT NULL DEFAULT 0,
    max_attempts        INTEGER NOT NULL,
    progress            TEXT NOT NULL,                      -- JSON
    error               TEXT,
    result              TEXT,                               -- JSON, once finished
    cancel_requested    INTEGER NOT NULL DEFAULT 0,
    lease_owner         TEXT,
    lease_expires_at    INTEGER,
    checkpoint          TEXT,                               -- optimiser state after the last stored generation
    idempotency_key     TEXT,
    body_hash           TEXT,
    UNIQUE (tenant, idempotency_key)
);
CREATE INDEX jobs_by_tenant ON jobs (tenant, seq);
CREATE INDEX jobs_claimable ON jobs (status, seq);

CREATE TABLE generations (
    job_id          TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    generation      INTEGER NOT NULL,
    evaluations     INTEGER NOT NULL,
    hypervolume     REAL NOT NULL,
    front_size      INTEGER NOT NULL,
    elapsed_seconds REAL NOT NULL,
    front           BLOB NOT NULL,                          -- see src/store/front.rs
    PRIMARY KEY (job_id, generation)
);

CREATE TABLE attempts (
    job_id      TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    attempt     INTEGER NOT NULL,
    worker      TEXT NOT NULL,
    started_at  INTEGER NOT NULL,
    ended_at    INTEGER,
    outcome     TEXT,
    PRIMARY KEY (job_id, attempt)
);
