INSERT INTO jobs (id, tenant, kind, status, label, document, run_document, layout, created_at,
                  max_attempts, progress, idempotency_key, body_hash, projected_bytes)
VALUES ($1, $2, $3, 'queued', $4, $5, $6, $7, CAST(ROUND(unixepoch('subsec') * 1000) AS INTEGER), $8, $9, $10, $11, $12)
