# @package _global_
# The nominal motion alone (no physics): recorded like a run (CSV, MCAP with /tf).
defaults:
  - override /gait: halfstep
name: nominal
plant: none
duration: 0.0
