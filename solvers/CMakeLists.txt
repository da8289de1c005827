# fmea::solvers — calibration (Ceres, NLopt). Filled in by the calibration work.
