/** npm run study -- verify <dir> : exit 0 on a valid package, 1 with the reason otherwise. */
import { verifyStudy } from '../../app/shared/study/reader.ts';
import { StudyError } from '../../app/shared/study/schema.ts';
import { dirSource } from '../studyFs.ts';
import { fail, parseFlags } from './args.ts';

const { positional } = parseFlags(process.argv.slice(2));
const [cmd, dir] = positional;
if (cmd !== 'verify' || !dir) fail('usage: npm run study -- verify <dir>');
try {
  const m = await verifyStudy(dirSource(dir));
  const ch = m.channels.map((c) => c.id).join(', ');
  process.stdout.write(
    `ok: ${dir}: ${m.chunks.length} chunks verified (channels ${ch}; MR ${m.modalities.mr!.phaseTimes.length} phases)\n`,
  );
} catch (e) {
  if (e instanceof StudyError) fail(`invalid study ${dir}: ${e.message}`);
  throw e;
}
