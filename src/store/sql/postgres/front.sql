-- Generation $3 of the tenant's job $1, or (NULL) the latest: its front's chain, the keyframe
-- and every generation after it up to the one asked for (a whole front is a chain of one).
WITH asked AS (
    SELECT generation, COALESCE(keyframe, generation) AS keyframe FROM generations
    WHERE job_id = $1 AND EXISTS (SELECT 1 FROM jobs WHERE id = $1 AND tenant = $2)
      AND ($3::bigint IS NULL OR generation = $3)
    ORDER BY generation DESC LIMIT 1)
SELECT g.generation, g.evaluations, g.hypervolume, g.elapsed_seconds, g.front
FROM generations g, asked
WHERE g.job_id = $1 AND g.generation BETWEEN asked.keyframe AND asked.generation
ORDER BY g.generation
