-- The hypervolume history read from an index alone (an index-only scan where the visibility map
-- allows): a summary read need not touch the table's rows, which hold the fronts.
CREATE INDEX generations_summaries
    ON generations (job_id, generation) INCLUDE (evaluations, hypervolume, front_size, elapsed_seconds);
