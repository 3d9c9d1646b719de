-- Generation $3 of the tenant's job $1, or (NULL) the latest.
SELECT generation, evaluations, hypervolume, elapsed_seconds, front
FROM generations
WHERE job_id = $1 AND EXISTS (SELECT 1 FROM jobs WHERE id = $1 AND tenant = $2)
  AND ($3::bigint IS NULL OR generation = $3)
ORDER BY generation DESC LIMIT 1
