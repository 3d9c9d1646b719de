-- Claims the oldest queued job for worker $1, for $2 seconds. A job another claimer holds
-- is passed over (SKIP LOCKED), never taken twice.
UPDATE jobs
SET status = 'running', attempts = attempts + 1, lease_owner = $1,
    lease_expires_at = now() + make_interval(secs => $2), started_at = COALESCE(started_at, now())
WHERE id = (SELECT id FROM jobs WHERE status = 'queued' AND NOT cancel_requested
            ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED)
RETURNING id, tenant, kind, status, label, created_at, started_at, finished_at, attempts,
       progress::text AS progress, error,
          run_document::text AS run_document, checkpoint
