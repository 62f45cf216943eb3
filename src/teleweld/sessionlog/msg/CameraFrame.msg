# A raw pose frame as the service received it (before any filter), for exact replay.
# header.stamp is the arrival time on the service clock.
std_msgs/Header header
float64 sender_time    # capture time on the sender's clock (s)
uint64 seq             # the sender's frame number (gaps are dropped frames)
string source          # camera | pen | replay | welder-sim
int64 cycle            # the robot cycle that took this frame in; -1 if not known
float64 x              # position in the input-device frame (mm)
float64 y
float64 z
float64 a              # orientation, KUKA A-B-C (deg): rotation about z, then y', then x''
float64 b
float64 c
