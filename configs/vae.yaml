# VAE baseline, i.i.d. frames with an N(0, I) prior; option: posterior diagonal|full|flow.
#   python train.py fit --config configs/vae.yaml [--data.env pointmass] [--model.posterior flow]
# Every other argument keeps its default (python train.py fit --model.help VAE lists them).
model:
  class_path: models.VAE
