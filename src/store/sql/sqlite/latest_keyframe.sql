-- The keyframe job $1's next delta is written against: the one its latest generation is (or uses).
SELECT generation, front FROM generations
WHERE job_id = $1 AND generation = (
    SELECT COALESCE(keyframe, generation) FROM generations WHERE job_id = $1
    ORDER BY generation DESC LIMIT 1)
