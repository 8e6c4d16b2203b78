# The main job's schedule (scripts/demo.sh): tiny.yaml with shorter stages, so that the whole
# story (synthesize, train, infer, evaluate) fits about 20 minutes on 2 CPU cores.
base: tiny.yaml
name: demo
stages:
  depth_motion:
    steps: 250
  flow:
    steps: 80
  hmp:
    steps: 40
schedule:
  checkpoint_every: 100
  validate_every: 125
