// Saves the whole X screen ($DISPLAY) as a PNG: java Screenshot.java OUT.png
// (JDK 11+ runs a single source file directly; no build step).
import java.awt.Rectangle;
import java.awt.Robot;
import java.awt.Toolkit;
import java.awt.image.BufferedImage;
import java.io.File;
import javax.imageio.ImageIO;

public class Screenshot {
    public static void main(String[] args) throws Exception {
        if (args.length != 1) {
            System.err.println("usage: java Screenshot.java OUT.png");
            System.exit(2);
        }
        Rectangle screen = new Rectangle(Toolkit.getDefaultToolkit().getScreenSize());
        BufferedImage img = new Robot().createScreenCapture(screen);
        if (!ImageIO.write(img, "png", new File(args[0]))) {
            System.err.println("Screenshot: no PNG writer");
            System.exit(1);
        }
        System.out.println("Screenshot: " + screen.width + "x" + screen.height + " -> " + args[0]);
    }
}
