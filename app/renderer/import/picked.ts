/** What the page checks of picked import files before the worker starts. */
import { isImageName } from '../../../preprocess/import/io.ts';
import type { NamedFile } from './protocol.ts';

/** How many of the picked files are image headers (the rest are data files they name). */
export const volumeCount = (files: NamedFile[]) => files.filter((f) => isImageName(f.name)).length;
