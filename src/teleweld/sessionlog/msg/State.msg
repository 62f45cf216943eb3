# The cell's state in one robot cycle: one message per cycle, stamped like the command.
std_msgs/Header header
uint64 cycle           # robot cycle number since the service started
string state           # tracking | extrapolating | resuming
uint8 state_code       # 0 tracking, 1 extrapolating, 2 resuming (for plots)
bool hand_valid        # false while the input is lost (no filtered hand this cycle)
float64 margin_mm      # the hand's distance to the nearest wall of the input box; NaN without a hand
bool near_edge         # the margin is below the box's warning margin
float64 compute_us     # time the cell spent on this cycle (µs); NaN when not measured
float64 input_t        # the cycle input's time on the service clock (s), exact: what a replay feeds; NaN if not given
