-- $8: the generation of the keyframe a delta front's chain starts from; NULL for a whole front.
INSERT INTO generations (job_id, generation, evaluations, hypervolume, front_size,
                         elapsed_seconds, front, keyframe)
VALUES ($1, $2, $3, $4, $5, $6, $7, $8)
