%YAML:1.0
---
condition: overcast
seed: "18446744073709551557"
world: 7
route: town-loop-1000m
source: "dub4-sim 0.1: [town] #3"
params_hash: "00ff17a9"
lateral_s: [ 0., 1.2500000000000000e+01, 40. ]
lateral_offset: [ 0., -4.0000000000000002e-01, 7.5000000000000000e-01 ]
log_format: 2
