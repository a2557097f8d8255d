# VRNN baseline (Chung et al. 2015), GRU state with a learned per-step prior; option: posterior diagonal|full|flow.
#   python train.py fit --config configs/vrnn.yaml [--data.env pointmass] [--model.posterior flow]
# Every other argument keeps its default (python train.py fit --model.help VRNN lists them).
model:
  class_path: models.VRNN
