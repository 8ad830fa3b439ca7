# A classified failure. category: perception, grasp, planning, placement, execution, sequence.
builtin_interfaces/Time stamp
string category
string kind
# Node path or driver where it happened.
string source
string message
# Piece letter, empty if none.
string piece
