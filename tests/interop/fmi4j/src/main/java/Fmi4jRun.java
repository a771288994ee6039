import java.io.File;
import java.io.PrintWriter;
import java.util.ArrayList;
import java.util.List;

import no.ntnu.ihb.fmi4j.importer.fmi2.CoSimulationSlave;
import no.ntnu.ihb.fmi4j.importer.fmi2.Fmu;
import no.ntnu.ihb.fmi4j.modeldescription.variables.Causality;
import no.ntnu.ihb.fmi4j.modeldescription.variables.RealVariable;

/** Runs an FMI 2.0 co-simulation FMU with FMI4j at a fixed step and writes every Real output at every
 *  communication point as CSV (time first, 17 significant digits).
 *  Usage: Fmi4jRun FMU STOP STEP OUT.csv [NAME=VALUE ...] (Real variables, set before setupExperiment). */
public final class Fmi4jRun {
    public static void main(String[] args) throws Exception {
        if (args.length < 4) {
            System.err.println("usage: Fmi4jRun FMU STOP STEP OUT.csv [NAME=VALUE ...]");
            System.exit(2);
        }
        double stop = Double.parseDouble(args[1]), step = Double.parseDouble(args[2]);
        try (Fmu fmu = Fmu.from(new File(args[0])); PrintWriter out = new PrintWriter(args[3])) {
            CoSimulationSlave slave = fmu.asCoSimulationFmu().newInstance();
            List<RealVariable> outputs = new ArrayList<>();
            for (RealVariable v : slave.getModelDescription().getModelVariables().getReals())
                if (v.getCausality() == Causality.OUTPUT) outputs.add(v);
            long[] vrs = new long[outputs.size()];
            StringBuilder header = new StringBuilder("\"time\"");
            for (int i = 0; i < vrs.length; i++) {
                vrs[i] = outputs.get(i).getValueReference();
                header.append(",\"").append(outputs.get(i).getName()).append('"');
            }
            out.println(header);
            for (int i = 4; i < args.length; i++) {
                String[] kv = args[i].split("=", 2);
                long vr = slave.getModelDescription().getModelVariables().getValueReference(kv[0]);
                slave.writeReal(new long[] {vr}, new double[] {Double.parseDouble(kv[1])});
            }
            if (!slave.setupExperiment(0.0, stop, 0.0)) throw new IllegalStateException("setupExperiment failed");
            slave.enterInitializationMode();
            if (!slave.exitInitializationMode()) throw new IllegalStateException("exitInitializationMode failed");
            long n = Math.round(stop / step);
            double[] values = new double[vrs.length];
            for (long k = 0; k <= n; k++) {
                if (k > 0 && !slave.doStep((k - 1) * step, step))
                    throw new IllegalStateException("doStep failed at t = " + (k - 1) * step);
                slave.readReal(vrs, values);
                StringBuilder row = new StringBuilder(String.format("%.17g", k * step));
                for (double v : values) row.append(',').append(String.format("%.17g", v));
                out.println(row);
            }
            slave.terminate();
            slave.close();
        }
    }
}
