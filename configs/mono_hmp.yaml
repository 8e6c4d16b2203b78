# Ablation "mono + HMP": monocular triplets, then FlowNet and the HMP fine-tuning.
base: tiny.yaml
name: tiny_mono_hmp
stereo: false
