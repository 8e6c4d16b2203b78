# Ablation "full": stereo + HMP (the paper's complete method); the same as tiny.yaml.
base: tiny.yaml
name: tiny_full
stereo: true
