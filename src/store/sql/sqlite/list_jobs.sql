-- A page of the tenant's jobs, newest first ($1 tenant, $2 status or NULL, $3 cursor or NULL, $4 limit).
SELECT seq, id, tenant, kind, status, label, created_at, started_at, finished_at, attempts, progress, error
FROM jobs
WHERE tenant = $1 AND ($2 IS NULL OR status = $2) AND ($3 IS NULL OR seq < $3)
ORDER BY seq DESC LIMIT $4
