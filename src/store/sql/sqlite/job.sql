-- A job of the tenant ($1 id, $2 tenant).
SELECT id, tenant, kind, status, label, created_at, started_at, finished_at, attempts, progress, error
FROM jobs WHERE id = $1 AND tenant = $2
