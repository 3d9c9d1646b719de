//! Objectives of a simulation (model.md, "Objectives"): shape error against a target, cost of the
//! magnetic material, work on the tip force. Targets live here too.
