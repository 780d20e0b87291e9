//! Calibration (MODEL.md section 7): archives, emitters (CVT-MAP-Elites, CMA-ES with IPOP
//! restarts, NSGA-III, random search) and the one executor that owns budgets, batched
//! evaluation, history, progress and checkpoints.
