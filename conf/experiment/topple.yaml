# @package _global_
# A push that topples the standing biped: fall detection ends the run cleanly.
defaults:
  - override /contact: footpad
name: topple
duration: 3.0
disturbance:
  pushes:
    - link: upper_trunk
      force: [400.0, 0.0, 0.0]
      point: [0.0, 0.0, 0.3]
      start: 0.5
      duration: 0.2
