/**
 * The system packages the tests need, found before any test starts: where one is missing and
 * this runs as root on Debian, it installs it with apt-get and says so; otherwise it stops at
 * once with the one command that installs them — never a timeout deep inside a test.
 *   npm run system [-- --check]   (--check: report only, install nothing)
 */
import { execFileSync } from 'node:child_process';
import { accessSync, constants, existsSync } from 'node:fs';
import { delimiter, join } from 'node:path';

interface Need {
  /** An absolute path (a program, or a file such as a plugin), or a command looked up on PATH. */
  binary: string;
  apt: string;
  for: string;
}

export const SYSTEM_NEEDS: readonly Need[] = [
  {
    binary: process.env.CHROMIUM ?? '/usr/bin/chromium',
    apt: 'chromium',
    for: 'the browser tests (WebGL2 on SwiftShader)',
  },
  { binary: 'redis-server', apt: 'redis-server', for: 'the relay on Redis' },
  { binary: 'Orthanc', apt: 'orthanc', for: 'the DICOMweb tests (a real PACS)' },
  {
    binary: '/usr/share/orthanc/plugins/libOrthancDicomWeb.so',
    apt: 'orthanc-dicomweb',
    for: "the DICOMweb tests (Orthanc's DICOMweb plugin)",
  },
  { binary: 'dsrdump', apt: 'dcmtk', for: "the DICOM export tests (dcmtk's dsrdump and dcmdump)" },
  {
    binary: 'pdftotext',
    apt: 'poppler-utils',
    for: "the report PDF's tests (poppler's pdftotext, pdffonts and pdfimages read it)",
  },
];

function found(binary: string): boolean {
  const runnable = (p: string) => {
    try {
      accessSync(p, constants.X_OK);
      return true;
    } catch {
      return false;
    }
  };
  // A path that is not a program (a plugin's .so) counts when it is there.
  if (binary.includes('/')) return /\.so$/.test(binary) ? existsSync(binary) : runnable(binary);
  return (process.env.PATH ?? '').split(delimiter).some((d) => d && runnable(join(d, binary)));
}

export function missingSystemPackages(): Need[] {
  return SYSTEM_NEEDS.filter((n) => !found(n.binary));
}

const missing = missingSystemPackages();
if (missing.length) {
  const packages = [...new Set(missing.map((n) => n.apt))];
  const list = missing.map((n) => `  ${n.binary} (apt ${n.apt}): ${n.for}`).join('\n');
  const canInstall =
    !process.argv.includes('--check') &&
    process.getuid?.() === 0 &&
    existsSync('/etc/debian_version') &&
    found('apt-get');
  if (!canInstall) {
    process.stderr.write(
      `Missing system packages:\n${list}\nInstall them with:\n  sudo apt-get update && sudo apt-get install -y ${packages.join(' ')}\n`,
    );
    process.exit(1);
  }
  process.stderr.write(
    `Missing system packages:\n${list}\nRunning as root on Debian: installing them with apt-get install -y ${packages.join(' ')}…\n`,
  );
  const env = { ...process.env, DEBIAN_FRONTEND: 'noninteractive' };
  const install = () =>
    execFileSync('apt-get', ['install', '-y', '-qq', ...packages], { stdio: 'inherit', env });
  try {
    install();
  } catch {
    // A fresh machine's package lists may be missing or old: refresh them once, then again.
    execFileSync('apt-get', ['update', '-qq'], { stdio: 'inherit', env });
    install();
  }
  const still = missingSystemPackages();
  if (still.length) {
    process.stderr.write(`Still missing after apt-get: ${still.map((n) => n.binary).join(', ')}\n`);
    process.exit(1);
  }
}
process.stderr.write(`System packages: ${SYSTEM_NEEDS.map((n) => `${n.apt} ✓`).join(', ')}\n`);
