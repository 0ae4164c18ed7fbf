# One point-sensor reading of oil concentration, taken by the vessel in the cell it crossed.

# stamp: sim time of the reading; frame_id: the map frame (the same as the GridMap's).
std_msgs/Header header

# Index of this reading in the mission's stream, counted from 0 with no gaps.
uint64 sequence

# Centre of the sampled cell in the map frame [m]; z is 0.
geometry_msgs/Point position

# Normalised concentration reading, clipped to [0, 1].
float32 value

# Standard deviation of the sensor's Gaussian noise that produced this reading [normalised units].
float32 noise_std
