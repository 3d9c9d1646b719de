-- The tenant's job $1's generations after $3 (at most $4), with the chains of their fronts: from
-- the first one's keyframe on.
WITH page AS (
    SELECT generation, COALESCE(keyframe, generation) AS keyframe FROM generations
    WHERE job_id = $1 AND EXISTS (SELECT 1 FROM jobs WHERE id = $1 AND tenant = $2)
      AND generation > $3
    ORDER BY generation LIMIT $4)
SELECT g.generation, g.evaluations, g.hypervolume, g.elapsed_seconds, g.front
FROM generations g
WHERE g.job_id = $1 AND g.generation >= (SELECT MIN(keyframe) FROM page)
  AND g.generation <= (SELECT MAX(generation) FROM page)
ORDER BY g.generation
