// Loads the duav types the way lcm-spy does (lcm.spy.LCMTypeDatabase scans the class path for
// classes with an LCM_FINGERPRINT), then decodes every event of an LCM log with the class that
// the fingerprint selects, and prints what it found:
//   TYPE <class> <fingerprint as 16 hex digits>      for every duav type on the class path
//   EVENT <channel> <class> <field>=<value> ...      for every event of the log
// Run: java -cp lcm.jar:duav_lcmtypes.jar JarCheck.java LOG
import java.io.DataInputStream;
import java.io.ByteArrayInputStream;
import java.lang.reflect.Field;
import java.lang.reflect.Modifier;
import java.util.Arrays;

public class JarCheck {
  public static void main(String[] args) throws Exception {
    lcm.spy.LCMTypeDatabase db = new lcm.spy.LCMTypeDatabase();
    for (String name : new String[] {"state_t", "command_t", "gains_t", "status_t", "run_info_t",
                                     "summary_t", "controller_input_t", "controller_output_t"}) {
      Class<?> cls = Class.forName("duav." + name);
      long fingerprint = cls.getField("LCM_FINGERPRINT").getLong(null);
      if (db.getClassByFingerprint(fingerprint) != cls) {
        throw new IllegalStateException("lcm-spy's type database does not map "
            + Long.toHexString(fingerprint) + " to " + cls.getName());
      }
      System.out.printf("TYPE %s %016x%n", cls.getName(), fingerprint);
    }

    lcm.logging.Log log = new lcm.logging.Log(args[0], "r");
    while (true) {
      lcm.logging.Log.Event event;
      try {
        event = log.readNext();
      } catch (java.io.EOFException end) {
        break;
      }
      long fingerprint = new DataInputStream(new ByteArrayInputStream(event.data)).readLong();
      Class<?> cls = db.getClassByFingerprint(fingerprint);
      if (cls == null) {
        System.out.println("EVENT " + event.channel + " unknown");
        continue;
      }
      // lcm-spy decodes with the byte[] constructor, which also verifies the fingerprint.
      Object msg = cls.getConstructor(byte[].class).newInstance((Object) event.data);
      StringBuilder line = new StringBuilder("EVENT " + event.channel + " " + cls.getName());
      for (Field f : cls.getFields()) {
        if (Modifier.isStatic(f.getModifiers())) continue;
        Object v = f.get(msg);
        String text = v == null ? "null"
            : v instanceof double[] ? Arrays.toString((double[]) v)
            : v instanceof long[] ? Arrays.toString((long[]) v)
            : v instanceof String[] ? Arrays.toString((String[]) v)
            : v instanceof String ? ((String) v).replace("\n", "\\n").replace(" ", "\\s")
            : v.toString();
        line.append(' ').append(f.getName()).append('=').append(text.replace(" ", ""));
      }
      System.out.println(line);
    }
    log.close();
  }
}
