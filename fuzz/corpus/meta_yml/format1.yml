%YAML:1.0
---
condition: real
seed: "0"
world: 0
route: ""
source: kitti import
params_hash: ""
lateral_s: []
lateral_offset: []
log_format: 1
