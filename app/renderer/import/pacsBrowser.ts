/**
 * The browser build's PACS (issue 32; pacsAccess.ts is the interface): the page's DICOMweb
 * client (pacsClient.ts) to a server on this page's origin (the `--pacs` forward by default),
 * the credentials per server in this tab's sessionStorage, the retrieve in the page (resumed
 * after a break or a Cancel: only what is missing is asked for), then the in-page import worker
 * (importRunner.ts) and the package opened as an import's is. Send Plan to PACS… reads and
 * stores through the export's portable core, loaded when first used.
 */
import type { PacsKeep } from '../../shared/pacsContract.ts';
import type { PickedStudy } from '../study/folderSource.ts';
import { ImportCancelled, ImportFailure, progressLine, startImport } from './importRunner.ts';
import type { OpenEnd, PacsAccess, PickedSeries } from './pacsAccess.ts';
import {
  DicomWebError,
  findSeries,
  findStudies,
  forwardPresent,
  forwardUrl,
  keepCredentials,
  keptCredentials,
  lastServer,
  pacsProblem,
  redactUrl,
  releaseHeld,
  retrievePicked,
  server,
  serverUrl,
  type Credentials,
} from './pacsClient.ts';

const kB = (n: number) => (n < 1e6 ? `${(n / 1e3).toFixed(1)} kB` : `${(n / 1e6).toFixed(1)} MB`);

export function browserPacs(o: { open: (p: PickedStudy) => Promise<boolean> }): PacsAccess {
  // The form's credentials as last used, per server: sessionStorage may be refused.
  const used = new Map<string, Credentials | null>();
  const credentialsOf = (url: string) => {
    const k = redactUrl(url);
    return used.has(k) ? used.get(k)! : keptCredentials(url);
  };
  const at = (url: string) => server(url, credentialsOf(url));
  let abort: AbortController | null = null;
  let cancelImport: (() => void) | null = null;

  const open = async (
    url: string,
    study: string,
    picked: PickedSeries,
    label: string,
    say: (text: string, fraction: number) => void,
  ): Promise<OpenEnd> => {
    const signal = (abort = new AbortController()).signal;
    let held = '';
    try {
      const files = await retrievePicked({ ...at(url), signal }, study, picked, (p) => {
        held = `${p.held}${p.of !== null ? ` of ${p.of}` : ''} instances`;
        const role = { mr: 'MR', us: 'ultrasound', labels: 'SEG' }[p.role];
        say(
          `Retrieving ${role} series ${p.series.number ?? ''}: ${held}, ${kB(p.bytes)}`,
          p.fraction,
        );
      });
      abort = null;
      releaseHeld(
        url,
        Object.values(picked).filter((x) => !!x),
      );
      // A SEG is one object (the masks of every phase); a series of several is not one SEG.
      if (files.labels && files.labels.length !== 1)
        throw new Error(
          `The label series holds ${files.labels.length} instances: one DICOM SEG of the study's masks is imported. Choose “none” for Labels.`,
        );
      say('Retrieved; importing…', 0);
      const running = startImport(
        {
          mr: files.mr!,
          mrDicomFolder: `series ${picked.mr!.number ?? picked.mr!.seriesInstanceUid}`,
          us: files.us ?? [],
          labels: files.labels ?? [],
          label,
        },
        (p) => say(progressLine(p), p.fraction),
      );
      cancelImport = running.cancel;
      const pkg = await running.result;
      cancelImport = null;
      say(`Imported in ${pkg.seconds.toFixed(0)} s; opening…`, 1);
      if (!(await o.open(pkg)))
        return { say: 'Imported, but the package could not be opened (see Study above).' };
      return { say: `Imported in ${pkg.seconds.toFixed(0)} s; opening…` };
    } catch (e) {
      abort = cancelImport = null;
      if (signal.aborted)
        return {
          say: `Retrieve cancelled${held ? ` with ${held} held` : ''}; Retrieve again fetches only what is missing.`,
        };
      if (e instanceof ImportCancelled) return { say: 'Import cancelled; nothing was stored.' };
      return {
        refuse:
          e instanceof ImportFailure
            ? `Import failed at “${e.step}”${e.file ? ` (${e.file})` : ''}: ${e.problem}`
            : `${pacsProblem(e)}${e instanceof DicomWebError ? ' — Retrieve again fetches only what is missing.' : ''}`,
      };
    }
  };

  return {
    credentials: { where: 'tab', kept: (url) => keptCredentials(url) },
    placeholder: 'same origin, e.g. /pacs',
    serverUrl,
    // The last server of this tab; else the forward of the app's own server, where there is one.
    defaultServer: async () => lastServer() ?? ((await forwardPresent()) ? forwardUrl() : null),
    useCredentials: async (url: string, c: Credentials | null, _keep: PacsKeep) => {
      used.set(redactUrl(url), c);
      keepCredentials(url, c);
    },
    search: async (url, q) => findStudies(at(url), q),
    series: async (url, study) => findSeries(at(url), study),
    open,
    cancel() {
      abort?.abort();
      cancelImport?.();
    },
    destination: (url) => ({
      name: redactUrl(url),
      async readSource(study, series) {
        const { readExportSource } = await import('../../../preprocess/export/dicomwebOut.ts');
        return readExportSource(at(url), study, series);
      },
      async store(study, files) {
        const { storeInstances } = await import('../../../preprocess/export/dicomwebOut.ts');
        await storeInstances(at(url), study, files);
      },
    }),
  };
}
