-- A job of the tenant about to change ($1 id, $2 tenant); BEGIN IMMEDIATE holds the write lock.
SELECT id, tenant, kind, status, label, created_at, started_at, finished_at, attempts, progress, error
FROM jobs WHERE id = $1 AND tenant = $2
