# How a field estimate scores against the ground truth: the paper's metrics, published by
# field_estimator right after each map once it has a ground truth (a simulation's; a vessel at
# sea has none, and then this topic is silent).

# stamp: the same stamp as the grid_map_msgs/GridMap it scores; frame_id: the map frame.
std_msgs/Header header

# Observations the map holds.
uint64 observation_count

# RMSE of the map's mean against the truth over the cells no reading was taken in [normalised units].
float64 rmse

# rmse divided by the RMSE of the estimator's first map (no readings): the paper's nRMSE.
float64 nrmse

# Intersection over union of the cells above 0.05 (the paper's tau) in the truth and the mean.
float64 iou
