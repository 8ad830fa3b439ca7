# A piece in the assembly: its orientation index and the figure cells it fills.
string piece
int32 orientation
# Cells as x0, y0, z0, x1, y1, z1, ... (integer figure coordinates).
int32[] cells
