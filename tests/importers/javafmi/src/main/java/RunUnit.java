import java.util.ArrayList;
import java.util.List;

import org.javafmi.modeldescription.ScalarVariable;
import org.javafmi.proxy.Status;
import org.javafmi.wrapper.Simulation;

/** Run one FMI 2.0 CS unit with its default inputs: java RunUnit UNIT.fmu STOP STEP; prints time and every Real
 *  output as CSV, each value as Java's shortest exact decimal of the double. */
public class RunUnit {
    public static void main(String[] args) {
        Simulation simulation = new Simulation(args[0]);
        double stop = Double.parseDouble(args[1]), step = Double.parseDouble(args[2]);
        List<String> outputs = new ArrayList<>();
        for (ScalarVariable v : simulation.getModelDescription().getModelVariables()) {
            if ("output".equals(v.getCausality()) && "Real".equals(v.getTypeName())) outputs.add(v.getName());
        }
        check(simulation.init(0.0, stop), "init");
        StringBuilder out = new StringBuilder("time");
        for (String name : outputs) out.append(',').append(name);
        out.append('\n');
        long n = Math.round(stop / step);
        for (long k = 0; k <= n; k++) {
            out.append(Double.toString(k * step));
            for (String name : outputs) out.append(',').append(Double.toString(simulation.read(name).asDouble()));
            out.append('\n');
            if (k < n) check(simulation.doStep(step), "doStep at step " + k);
        }
        check(simulation.terminate(), "terminate");
        System.out.print(out);
    }

    private static void check(Status status, String what) {
        if (status != Status.OK && status != Status.WARNING) {
            System.err.println(what + " returned " + status);
            System.exit(2);
        }
    }
}
