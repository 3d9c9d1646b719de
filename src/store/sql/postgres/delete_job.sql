-- Its generations and attempts go with it (ON DELETE CASCADE).
DELETE FROM jobs WHERE id = $1
