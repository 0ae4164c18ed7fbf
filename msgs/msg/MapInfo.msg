# What went into a field estimate, published by field_estimator right after each map.

# stamp: the same stamp as the grid_map_msgs/GridMap it describes; frame_id: the map frame.
std_msgs/Header header

# Observations received so far and contained in the map (rejected ones included in neither).
uint64 observation_count

# Observations set aside as unusable (NaN or infinite value, outside the grid).
uint64 rejected_count

# Field model that made the map (ensemble, gp, myopic).
string model

# Wall time the model took for this map [ms].
float64 model_ms
