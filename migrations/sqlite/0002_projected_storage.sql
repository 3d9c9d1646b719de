-- What a job may store at most, as projected when it was submitted: a tenant's storage quota
-- bounds the sum over its jobs. Jobs from before count as 0.
ALTER TABLE jobs ADD COLUMN projected_bytes INTEGER NOT NULL DEFAULT 0;
