SELECT generation, evaluations, hypervolume, front_size, elapsed_seconds
FROM generations
WHERE job_id = $1 AND EXISTS (SELECT 1 FROM jobs WHERE id = $1 AND tenant = $2)
  AND generation > $3
ORDER BY generation
