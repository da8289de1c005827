import json, sys
g = json.load(open(sys.argv[1]))
g["name"] = "Cooling water pump P-101 (as observed)"
# What the plant's maintenance records say happens, where the expert's worksheet is off:
truth = {
  ("cavitation_at_low_suction_pressure", "impeller_erosion"): 0.6,
  ("cavitation_at_low_suction_pressure", "excessive_vibration"): 0.4,
  ("shaft_misalignment", "mechanical_seal_leak"): 0.45,
  ("shaft_misalignment", "excessive_vibration"): 0.4,
  ("shaft_misalignment", "bearing_seizure"): 0.15,
  ("bearing_seizure", "loss_of_cooling_flow"): 0.8,
  ("bearing_seizure", "unplanned_process_shutdown_hot"): 0.2,
}
for l in g["links"]:
    k = (l["from"], l["to"])
    if k in truth: l["p"] = truth[k]
json.dump(g, open(sys.argv[2], "w"), indent=2)
