# An extrapolation fitted at a footswitch press; the robot now follows it.
std_msgs/Header header
string method          # the extrapolation method (teleweld, paper, ...)
string mode            # line | pattern
string[] axes          # the extrapolated axes (e.g. y, z)
float64 period_s       # the weave period; NaN for a straight line
float64 confidence     # the method's confidence in [0, 1]; NaN when it has none
float64 fit_ms         # how long the fit took (outside the cycle)
string details_json    # the whole fit summary as one JSON object
