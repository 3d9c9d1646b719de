-- Documents as `json` text, kept exactly as serialised (see the migration).
INSERT INTO jobs (id, tenant, kind, status, label, document, run_document, layout,
                  max_attempts, progress, idempotency_key, body_hash, projected_bytes)
VALUES ($1, $2, $3, 'queued', $4, $5::text::json, $6::text::json, $7::text::jsonb,
        $8, $9::text::jsonb, $10, $11, $12)
