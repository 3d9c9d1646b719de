-- Its generations and attempts go with it (ON DELETE CASCADE; foreign keys are on).
DELETE FROM jobs WHERE id = $1
