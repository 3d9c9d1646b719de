-- Checkpoints are stored as bytes, in the worker's compact form (the population as f64s): a
-- population-10,000 checkpoint was 5.5 MB of JSON rewritten every generation. The JSON that
-- earlier versions stored stays readable as its UTF-8 bytes.
ALTER TABLE jobs ALTER COLUMN checkpoint TYPE BYTEA USING convert_to(checkpoint::text, 'UTF8');
