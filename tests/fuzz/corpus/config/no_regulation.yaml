# Figure 5: pure wall tracking without distance regulation.
sensor: ideal   # the paper's simulator: exact flow at the bearings
world: corner_room
duration: 10min
no-distance-control: true
