// Double-clicks at a screen position through the X server's XTEST extension (java.awt.Robot):
// spy_screenshot.sh uses it to open lcm-spy's viewer of one channel. Run:
//   DISPLAY=:N java XClick.java X Y
import java.awt.Robot;
import java.awt.event.InputEvent;

public class XClick {
  public static void main(String[] args) throws Exception {
    Robot robot = new Robot();
    robot.setAutoDelay(60);
    robot.mouseMove(Integer.parseInt(args[0]), Integer.parseInt(args[1]));
    for (int i = 0; i < 2; ++i) {
      robot.mousePress(InputEvent.BUTTON1_DOWN_MASK);
      robot.mouseRelease(InputEvent.BUTTON1_DOWN_MASK);
    }
    robot.waitForIdle();
  }
}
