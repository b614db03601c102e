// SpyProbe: run Debian's lcm-spy (lcm.spy.Spy, the real GUI) in this JVM,
// wait, then read what its channel table shows, row by row, and save a
// screenshot of the screen.  Used by tests/vcan/guest_lcm_spy.sh (and
// guest_flight_log_spy.sh, on a played log) to check
// that lcm-spy stays up beside a live run and decodes every channel.
//
// usage: java -cp ... [-Dprobe.until=FILE] [-Dprobe.view=CHANNEL] SpyProbe SECONDS
//        SCREENSHOT.png [lcm-spy args...]
import java.awt.Component;
import java.awt.Container;
import java.awt.Frame;
import java.awt.Rectangle;
import java.awt.Robot;
import java.awt.Toolkit;
import java.io.File;
import javax.imageio.ImageIO;
import javax.swing.JTable;
import javax.swing.SwingUtilities;

public class SpyProbe {
    static JTable findTable(Component c) {
        if (c instanceof JTable)
            return (JTable) c;
        if (c instanceof Container)
            for (Component k : ((Container) c).getComponents()) {
                JTable t = findTable(k);
                if (t != null)
                    return t;
            }
        return null;
    }

    // where the probe is, on stderr, so that a slow or stalled run says
    // which step it was in (milliseconds since the JVM started)
    static void step(String what) {
        System.err.println("probe: " + java.lang.management.ManagementFactory.getRuntimeMXBean().getUptime()
                           + " ms: " + what);
    }

    public static void main(String[] args) throws Exception {
        int seconds = Integer.parseInt(args[0]);
        String shot = args[1];
        String[] spyArgs = new String[args.length - 2];
        System.arraycopy(args, 2, spyArgs, 0, spyArgs.length);
        step("starting lcm-spy");
        lcm.spy.Spy.main(spyArgs);
        // -Dprobe.until=FILE: stop watching as soon as FILE exists (a test
        // makes it once it has played a log), SECONDS at most
        final String until = System.getProperty("probe.until");
        step("lcm-spy up, watching for " + seconds + " s" + (until != null ? " or until " + until : ""));
        long end = System.currentTimeMillis() + seconds * 1000L;
        while (System.currentTimeMillis() < end && (until == null || !new File(until).exists()))
            Thread.sleep(until == null ? Math.max(1L, end - System.currentTimeMillis()) : 100L);
        if (until != null)
            step(new File(until).exists() ? until + " is there" : until + " never came");
        final StringBuilder out = new StringBuilder();
        SwingUtilities.invokeAndWait(() -> {
            for (Frame f : Frame.getFrames()) {
                JTable t = findTable(f);
                if (t == null)
                    continue;
                out.append("frame: ").append(f.getTitle()).append('\n');
                for (int c = 0; c < t.getColumnCount(); c++)
                    out.append(c == 0 ? "" : "\t").append(t.getColumnName(c));
                out.append('\n');
                for (int r = 0; r < t.getRowCount(); r++) {
                    for (int c = 0; c < t.getColumnCount(); c++)
                        out.append(c == 0 ? "row: " : "\t").append(t.getValueAt(r, c));
                    out.append('\n');
                }
            }
        });
        System.out.print(out);
        step("table read");
        // open a channel's viewer, as a person would (double click):
        // GYROD_OBSERVER by default (-Dprobe.view=CHANNEL); GYROD_CYCLE's
        // 10-cycle batches are ~600 rows that an emulated guest paints slowly
        final String view = System.getProperty("probe.view", "GYROD_OBSERVER");
        final java.awt.Point[] at = new java.awt.Point[1];
        SwingUtilities.invokeAndWait(() -> {
            for (Frame f : Frame.getFrames()) {
                JTable t = findTable(f);
                if (t == null)
                    continue;
                for (int r = 0; r < t.getRowCount(); r++)
                    if (view.equals(String.valueOf(t.getValueAt(r, 0)))) {
                        Rectangle cell = t.getCellRect(r, 0, true);
                        java.awt.Point o = t.getLocationOnScreen();
                        at[0] = new java.awt.Point(o.x + cell.x + 20, o.y + cell.y + cell.height / 2);
                    }
            }
        });
        Robot robot = new Robot();
        if (at[0] != null) {
            robot.mouseMove(at[0].x, at[0].y);
            for (int i = 0; i < 2; i++) {
                robot.mousePress(java.awt.event.InputEvent.BUTTON1_DOWN_MASK);
                robot.mouseRelease(java.awt.event.InputEvent.BUTTON1_DOWN_MASK);
            }
            // the viewer is a window of its own, opened over the table once
            // the clicks are processed: wait for it, then lay the table out
            // across the top of the screen and the viewer below it, so that
            // the screenshot shows both
            final java.awt.Dimension sz = Toolkit.getDefaultToolkit().getScreenSize();
            for (int tries = 0; tries < 100; tries++) {
                final boolean[] done = { false };
                SwingUtilities.invokeAndWait(() -> {
                    java.awt.Window spy = null, viewer = null;
                    for (java.awt.Window w : java.awt.Window.getWindows()) {
                        if (!w.isShowing())
                            continue;
                        if (findTable(w) != null) spy = w; else if (w.getWidth() > 100) viewer = w;
                    }
                    if (spy != null && viewer != null) {
                        spy.setBounds(0, 0, sz.width, 240);
                        viewer.setBounds(0, 240, sz.width, sz.height - 240);
                        done[0] = true;
                    }
                });
                if (done[0])
                    break;
                Thread.sleep(100);
            }
            step("viewer open");
            Thread.sleep(Integer.getInteger("probe.viewer.ms", 8000));
        }
        Rectangle screen = new Rectangle(Toolkit.getDefaultToolkit().getScreenSize());
        step("taking the screenshot");
        ImageIO.write(robot.createScreenCapture(screen), "png", new File(shot));
        step("done");
        System.out.flush();
        System.exit(0);
    }
}
