-- What the reaper settles: expired leases, and queued jobs a client asked to cancel. Rows
-- another claimer is settling are skipped, never waited for.
SELECT id, status, attempts, failed_attempts, max_attempts, cancel_requested, error
FROM jobs
WHERE (status = 'running' AND lease_expires_at < now()) OR (status = 'queued' AND cancel_requested)
ORDER BY seq
FOR UPDATE SKIP LOCKED
