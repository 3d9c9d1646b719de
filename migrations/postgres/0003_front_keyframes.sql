-- A generation's front may be a delta against an earlier whole front of its job (a keyframe,
-- see src/store/front.rs): `keyframe` is that generation, NULL for a whole front (all fronts
-- stored before).
ALTER TABLE generations ADD COLUMN keyframe BIGINT;
