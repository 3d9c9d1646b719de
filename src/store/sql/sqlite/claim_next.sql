-- Claims the oldest queued job for worker $1, for $2 seconds. BEGIN IMMEDIATE keeps other claimers out.
UPDATE jobs
SET status = 'running', attempts = attempts + 1, lease_owner = $1,
    lease_expires_at = CAST(ROUND(unixepoch('subsec') * 1000) AS INTEGER) + CAST($2 * 1000 AS INTEGER), started_at = COALESCE(started_at, CAST(ROUND(unixepoch('subsec') * 1000) AS INTEGER))
WHERE id = (SELECT id FROM jobs WHERE status = 'queued' AND cancel_requested = 0 ORDER BY seq LIMIT 1)
RETURNING id, tenant, kind, status, label, created_at, started_at, finished_at, attempts, progress, error, run_document, checkpoint
