-- The tenant's job created with this Idempotency-Key ($1 tenant, $2 key).
SELECT id, body_hash FROM jobs WHERE tenant = $1 AND idempotency_key = $2
