# The world model (the blackboard), written whenever it changes.
builtin_interfaces/Time stamp
string target_figure
# Cells of the target figure as x0, y0, z0, x1, ... (integer figure coordinates).
int32[] target_cells
soma_msgs/PlacedPiece[] placed
soma_msgs/PieceTrack[] pieces
# Every other blackboard entry, printed as text.
soma_msgs/KeyValue[] entries
