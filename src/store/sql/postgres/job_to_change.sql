-- A job of the tenant about to change ($1 id, $2 tenant), its row locked until the transaction ends.
SELECT id, tenant, kind, status, label, created_at, started_at, finished_at, attempts,
       progress::text AS progress, error
FROM jobs WHERE id = $1 AND tenant = $2 FOR UPDATE
