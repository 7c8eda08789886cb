/**
 * The plan's SR as an independent reader sees it: dcmtk's `dsrdump +Pl` of the file, checked
 * against the report's input it was written from — the patient from the PACS, the observer,
 * one measurement group a phase (tracking id, trigger delay, both diameters with their
 * derivation, the area, every rim by name, the septal length), the device group with its
 * catalogue size, discs and every fit warning. Shared by the Node export test and the app's
 * Send Plan to PACS… test.
 */
import { execFile } from 'node:child_process';
import { existsSync } from 'node:fs';
import { delimiter, join } from 'node:path';
import { promisify } from 'node:util';
import { expect } from 'vitest';
import type { ReportInput } from '../../app/shared/plan/report.ts';
import { RIMS } from '../../app/shared/schema/rims.ts';
import { decimal, triggerDelayMs } from '../../preprocess/export/dicomDataset.ts';

const exec = promisify(execFile);
/** dcmtk's readers: their dump of a SEG's per-frame groups runs to megabytes. */
export const runDcmtk = (cmd: string, args: string[]) => exec(cmd, args, { maxBuffer: 1 << 28 });

/** Why dcmtk's readers cannot run here (for `ctx.skip`), or null. */
export const dcmtkMissing = () =>
  ['dsrdump', 'dcmdump'].some(
    (b) => !(process.env.PATH ?? '').split(delimiter).some((d) => d && existsSync(join(d, b))),
  )
    ? 'dcmtk is not installed (apt-get install dcmtk): dsrdump and dcmdump read the objects'
    : null;

const esc = (s: string) => s.replace(/[.*+?^${}()|[\]\\]/g, '\\$&');

/** `dsrdump +Pl <file>` read back to `input`'s measurements; the device group's text. */
export async function expectSrDump(
  file: string,
  input: ReportInput,
  o: { patientName: string; patientId: string; author: string },
): Promise<void> {
  const r = await runDcmtk('dsrdump', ['+Pl', file]);
  expect(r.stderr).toBe(''); // no warning about a missing or wrong attribute
  const text = r.stdout;
  expect(text).toContain(`Patient             : ${o.patientName} (#${o.patientId})`);
  expect(text).toContain(`<has obs context PNAME:(,,"Person Observer Name")="${o.author}">`);
  const groups = text.split('<contains CONTAINER:(,,"Measurement Group")').slice(1);
  const n = input.plan.phases.length;
  expect(groups).toHaveLength(n + 1);
  input.plan.phases.forEach((p, k) => {
    const g = groups[k]!;
    const ms = triggerDelayMs(input.study.phaseTimes[k]!, input.study.heartRateBpm);
    expect(g).toContain(
      `"Tracking Identifier")="MR phase ${k + 1} of ${n} (${decimal(ms, 1)} ms)"`,
    );
    expect(g).toContain(
      `"Trigger delay from the R wave")="${decimal(ms)}" (ms,UCUM,"millisecond")`,
    );
    if (!p.ok) throw new Error(`phase ${k + 1} of the phantom was not measured: ${p.reason}`);
    const mm = (v: number | null) => `="${decimal(v!)}" (mm,UCUM,"millimeter")`;
    for (const [v, code] of [
      [p.maxDiameterMm, '56851009,SCT,"Maximum"'],
      [p.minDiameterMm, '255605001,SCT,"Minimum"'],
    ] as const)
      expect(g).toMatch(
        new RegExp(
          `"Diameter"\\)${esc(mm(v))}>\\s+<has concept mod CODE:\\(,,"Derivation"\\)=\\(${esc(code)}\\)>`,
        ),
      );
    expect(g).toContain(`"Area")="${decimal(p.areaMm2)}" (mm2,UCUM,"square millimeter")`);
    for (const rim of RIMS) expect(g).toContain(`"${rim.name} rim")${mm(p.rimsMm[rim.id])}`);
    expect(g).toContain(`"Septal length through the defect")${mm(p.septalLengthMm)}`);
  });
  const device = groups.at(-1)!;
  const d = input.device;
  expect(device).toContain(`"Planned closure device")="${d.model}"`);
  expect(device).toContain(`"Device family")="Amplatzer Septal Occluder"`);
  expect(device).toContain(`"Catalogue size")="${d.model}"`);
  expect(device).toContain(`"Device waist diameter")="${decimal(d.waistMm)}" (mm`);
  expect(device).toContain(`"Left atrial disc diameter")="${decimal(d.laDiscMm)}" (mm`);
  expect(device).toContain(`"Right atrial disc diameter")="${decimal(d.raDiscMm)}" (mm`);
  for (const w of input.fit.warnings)
    expect(device).toContain(`"Fit warning")="${w.severity}: ${w.text}"`);
}
