%YAML:1.0
---
pod:
  rate_hz: 16
  start_node: -1
  clock: virtual
map:
  cache_nodes: 1024
localiser:
  policy: distance
  search_radius_m: 15
vo:
  fast:
    threshold: 20
