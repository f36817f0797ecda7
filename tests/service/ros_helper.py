#!/usr/bin/python3
"""Helpers of the ROS node test (Debian's python3-rosbag and rospy).

  ros_helper.py write-bag STREAM.csv OUT.bag TOPIC
      writes nav_msgs/Odometry messages (header stamp = t, twist in the
      child frame = vx,vy,vz) from a velocity-stream CSV.
  ros_helper.py listen OUT.csv SECONDS
      records every /diagnostics status as stamp_s,name,level,message until
      SECONDS of wall time have passed.
"""
import csv
import sys


def write_bag(stream_path, bag_path, topic):
    import rosbag
    import rospy
    from nav_msgs.msg import Odometry
    rows = [line for line in open(stream_path) if not line.startswith('#')]
    reader = csv.DictReader(rows)
    with rosbag.Bag(bag_path, 'w') as bag:
        for seq, row in enumerate(reader):
            t = float(row['t'])
            msg = Odometry()
            msg.header.seq = seq
            msg.header.stamp = rospy.Time.from_sec(t)
            msg.header.frame_id = 'odom'
            msg.child_frame_id = 'base_link'
            msg.twist.twist.linear.x = float(row['vx'])
            msg.twist.twist.linear.y = float(row['vy'])
            msg.twist.twist.linear.z = float(row['vz'])
            bag.write(topic, msg, msg.header.stamp)


def listen(out_path, seconds):
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray
    out = open(out_path, 'w', buffering=1)
    out.write('stamp_s,name,level,message\n')

    def on_array(array):
        for status in array.status:
            out.write('%r,%s,%d,%s\n' % (array.header.stamp.to_sec(), status.name,
                                         ord(status.level) if isinstance(status.level, bytes)
                                         else status.level, status.message))
    rospy.init_node('lostplot_test_listener', anonymous=True)
    rospy.Subscriber('/diagnostics', DiagnosticArray, on_array, queue_size=100000)
    out.flush()
    open(out_path + '.ready', 'w').close()
    rospy.sleep(float(seconds))


if __name__ == '__main__':
    if sys.argv[1] == 'write-bag':
        write_bag(sys.argv[2], sys.argv[3], sys.argv[4])
    elif sys.argv[1] == 'listen':
        listen(sys.argv[2], sys.argv[3])
    else:
        sys.exit('unknown mode ' + sys.argv[1])
