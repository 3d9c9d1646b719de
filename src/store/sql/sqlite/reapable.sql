-- What the reaper settles: expired leases, and queued jobs a client asked to cancel.
SELECT id, status, attempts, failed_attempts, max_attempts, cancel_requested, error
FROM jobs
WHERE (status = 'running' AND lease_expires_at < CAST(ROUND(unixepoch('subsec') * 1000) AS INTEGER)) OR (status = 'queued' AND cancel_requested = 1)
ORDER BY seq
