%YAML:1.0
---
pod:
  rate_hz: 10
===
pod.rate_hz=8
map.cache_nodes=600
pod.clock=virtual
localiser.policy=path
pod.mlockall=false
