# Progress of one informative-path-planning mission, published after every decision.

# stamp: sim time of the decision; frame_id: the map frame.
std_msgs/Header header

# Decision steps taken so far.
uint32 step

# Euclidean path length travelled so far [m].
float64 distance_travelled_m

# Path length left in the mission budget [m].
float64 budget_left_m

# Name of the planner that took this decision (eps_greedy, value_greedy, uncertainty_greedy, mcts, orienteering).
string active_planner

# Name of the field model behind the map used (ensemble, gp, myopic).
string active_model

# Observations contained in the map the decision was taken on.
uint64 observation_count

# True once the budget is spent and the mission is over.
bool finished
