-- The tenant's job $1's generations after $3 (at most $4), each with the keyframe a delta needs.
SELECT g.generation, g.evaluations, g.hypervolume, g.elapsed_seconds, g.front, k.front AS keyframe
FROM generations g
LEFT JOIN generations k ON k.job_id = g.job_id AND k.generation = g.keyframe
WHERE g.job_id = $1 AND EXISTS (SELECT 1 FROM jobs WHERE id = $1 AND tenant = $2)
  AND g.generation > $3
ORDER BY g.generation LIMIT $4
