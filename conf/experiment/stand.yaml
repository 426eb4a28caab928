# @package _global_
# The biped stands 2 s on flat ground under the stand-in PD controller.
name: stand
duration: 2.0
