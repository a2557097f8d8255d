# Status: UNTESTED. The point-mass settings (the code's defaults); Δt comes from the environment.
# No setting is known yet to make this environment P-controllable from pixels.
data:
  env: panda_base45
