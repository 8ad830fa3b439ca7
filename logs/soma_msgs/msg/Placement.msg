# A placement the policy (or the exact solver) chose for the current piece.
builtin_interfaces/Time stamp
string piece
int32 orientation
# Anchor cell (x, y, z) in figure coordinates.
int32[3] cell
# Who chose: dqn, solver, operator.
string source
uint32 action
float32 q_value
# Number of legal actions in this state (the action mask's size).
uint32 mask_size
# The best legal alternatives, best first, with their Q-values.
uint32[] candidate_actions
float32[] candidate_q_values
