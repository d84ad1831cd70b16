# A short regulated flight along the 60 m corridor (keys are the long option
# names of `wallflow sim`; '_' works as '-'; lists as YAML sequences).
sensor: ideal   # the paper's simulator: exact flow at the bearings
world: corridor
start: [5, 0.25, 0deg]
duration: 90s
speed: 0.5
distance: 1.0
gain: 1.0
side: auto
