# @package _global_
# The biped stands 2 s on flat ground on the elastic footpad under the stand-in PD controller.
defaults:
  - override /contact: footpad
name: stand
duration: 2.0
