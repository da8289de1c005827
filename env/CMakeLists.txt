# fmea::env — the hazardous coverage world. Filled in by the env work.
