# The paper's Figure 7 run: 12 simulated hours in the corner room with Gaussian
# flow noise of 11.6 % of the mean |flow| (0.003 against 0.0258).
#   wallflow sim --config data/configs/fig7_noise.yaml --out runs/fig7
sensor: ideal   # the paper's simulator: exact flow at the bearings
world: corner_room
duration: 12h
flow-noise-rel: 0.116
seed: 1
log-every: 200
