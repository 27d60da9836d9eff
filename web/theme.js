// Colours shared by the canvas map, the DOM lists and the chart, so one robot or alarm level
// looks the same everywhere. Canvas code cannot read CSS custom properties cheaply per frame,
// so the palette lives here and style.css repeats the few colours it needs.

export const MAP_BG = '#0a0d12';          // unknown cells are transparent and show this
export const MAP_FREE = [38, 56, 78];     // dark grey-blue
export const MAP_OCCUPIED = [236, 240, 244]; // near white

// Robot colours avoid amber, red and magenta, which mean alarm levels.
export const ROBOT_COLOURS = [
  '#22d3ee', // cyan
  '#4ade80', // green
  '#60a5fa', // blue
  '#a3e635', // lime
  '#2dd4bf', // teal
  '#a5b4fc', // lavender
  '#7dd3fc', // sky
  '#86efac', // mint
];
export const ROBOT_LOST = '#7c8794';

export const LEVELS = ['A1', 'A2', 'IDLH']; // least to most severe
export const LEVEL_COLOURS = {
  A1: '#ffb020',   // amber
  A2: '#ff3b3b',   // red
  IDLH: '#e040fb', // magenta
};
export const LEVEL_UNKNOWN = '#9aa7b4';

export function levelColour(level) {
  return LEVEL_COLOURS[level] || LEVEL_UNKNOWN;
}

// Fixed colours for the common mine gases keep a chart readable when a robot is re-selected;
// anything else falls back to the extra list by order of appearance.
const GAS_COLOURS = {
  CH4: '#ffd166',
  CO: '#ff8fab',
  H2S: '#7bdff2',
  O2: '#b5e48c',
  CO2: '#cdb4db',
  NO2: '#f4a261',
  SO2: '#90dbf4',
  H2: '#e9edc9',
};
const GAS_EXTRA = ['#f8f9fa', '#ffc6ff', '#caffbf', '#9bf6ff', '#fdffb6', '#bdb2ff'];

export function gasColour(gas, fallbackIndex) {
  return GAS_COLOURS[gas] || GAS_EXTRA[fallbackIndex % GAS_EXTRA.length];
}
