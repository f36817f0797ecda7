#!/usr/bin/python3
"""Helpers of the ROS node test (Debian's python3-rosbag and rospy).

  ros_helper.py write-bag STREAM.csv OUT.bag TOPIC
      writes nav_msgs/Odometry messages (header stamp = t, twist in the
      child frame = vx,vy,vz) from a velocity-stream CSV.
  ros_helper.py write-bag-imu STREAM.csv OUT.bag ODOM_TOPIC IMU_TOPIC LINES.txt NAME OFFSET_S [IMU_FRAME]
      from a stream with the IMU channel's columns (qw..qz, ax..wz), stamps
      moved by OFFSET_S: nav_msgs/Odometry with the attitude as its
      orientation, and sensor_msgs/Imu at twice its rate (each row's interval
      mean at the interval's middle and its end); and the same samples as
      `lostplot serve` lines for estimator NAME, in time order (each
      velocity after the IMU up to its stamp and its attitude), at the
      stamps the node reads (sec + 1e-9 nsec, as ros::Time::toSec). The
      Imu's frame_id is IMU_FRAME (default base_link, the odometry's child).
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


def write_bag_imu(stream_path, bag_path, odom_topic, imu_topic, lines_path, name, offset,
                  imu_frame='base_link'):
    import rosbag
    import rospy
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu
    rows = list(csv.DictReader([line for line in open(stream_path)
                                if not line.startswith('#')]))

    def stamp(t):
        s = rospy.Time.from_sec(t + offset)
        return s, float(s.secs) + 1e-9 * float(s.nsecs)

    lines = []
    with rosbag.Bag(bag_path, 'w') as bag:
        for i, row in enumerate(rows):
            t, t_s = stamp(float(row['t']))
            imu = [row[k] for k in ('ax', 'ay', 'az', 'wx', 'wy', 'wz')]
            stamps = [(t, t_s)] if i == 0 else [
                stamp((float(rows[i - 1]['t']) + float(row['t'])) / 2.0), (t, t_s)]
            for s, s_s in stamps:
                msg = Imu()
                msg.header.stamp = s
                msg.header.frame_id = imu_frame
                msg.orientation.w = 1.0
                (msg.linear_acceleration.x, msg.linear_acceleration.y,
                 msg.linear_acceleration.z) = map(float, imu[:3])
                (msg.angular_velocity.x, msg.angular_velocity.y,
                 msg.angular_velocity.z) = map(float, imu[3:])
                bag.write(imu_topic, msg, s)
                lines.append('%s,imu,%r,%s' % (name, s_s, ','.join(repr(float(x)) for x in imu)))
            msg = Odometry()
            msg.header.seq = i
            msg.header.stamp = t
            msg.header.frame_id = 'odom'
            msg.child_frame_id = 'base_link'
            o = msg.pose.pose.orientation
            o.w, o.x, o.y, o.z = (float(row[k]) for k in ('qw', 'qx', 'qy', 'qz'))
            v = [float(row[k]) for k in ('vx', 'vy', 'vz')]
            msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.linear.z = v
            bag.write(odom_topic, msg, t)
            lines.append('%s,att,%r,%r,%r,%r,%r' % (name, t_s, o.w, o.x, o.y, o.z))
            lines.append('%s,%r,%r,%r,%r' % (name, t_s, v[0], v[1], v[2]))
    with open(lines_path, 'w') as out:
        out.write('\n'.join(lines) + '\n')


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
    elif sys.argv[1] == 'write-bag-imu':
        write_bag_imu(sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5], sys.argv[6],
                      sys.argv[7], float(sys.argv[8]), *sys.argv[9:10])
    elif sys.argv[1] == 'listen':
        listen(sys.argv[2], sys.argv[3])
    else:
        sys.exit('unknown mode ' + sys.argv[1])
