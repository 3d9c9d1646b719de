-- The chain the next front of job $1 is written after: its latest generation's, from the keyframe.
SELECT generation, evaluations, hypervolume, elapsed_seconds, front FROM generations
WHERE job_id = $1 AND generation >= (
    SELECT COALESCE(keyframe, generation) FROM generations WHERE job_id = $1
    ORDER BY generation DESC LIMIT 1)
ORDER BY generation
