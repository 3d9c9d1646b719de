INSERT INTO generations (job_id, generation, evaluations, hypervolume, front_size,
                         elapsed_seconds, front)
VALUES ($1, $2, $3, $4, $5, $6, $7)
