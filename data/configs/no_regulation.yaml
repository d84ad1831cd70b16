# Figure 5: pure wall tracking without distance regulation.
world: corner_room
duration: 10min
no-distance-control: true
