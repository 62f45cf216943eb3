# Something the controller did (state change, refused press, fit started, ...).
std_msgs/Header header
string kind            # state | refused | fitting | waiting | fit
string message         # a sentence for the operator
string details_json    # machine-readable facts as one JSON object ("{}" when none)
